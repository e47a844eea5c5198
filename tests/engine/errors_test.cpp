// Bad input gives a kp::Error that names the op, the shapes and the fix; nothing crashes or hangs.
#include "engine/functional.h"
#include "engine/ops/batchnorm.h"
#include "engine/ops/concat.h"
#include "engine/ops/conv2d.h"
#include "engine/ops/pointwise.h"
#include "engine/ops/spatial.h"
#include "tests/engine/test_util.h"
#include "tests/expect_error.h"

namespace kp::test {
namespace {

TEST(Errors, ConvMismatchedChannelsNamesShapesAndFix) {
  Tensor x = Tensor::zeros(ctx(), {2, 6, 12, 18});
  Tensor w = Tensor::zeros(ctx(), {8, 5, 3, 3});
  expect_error([&] { ops::conv2d(x, w, {}, 1); }, {"conv2d", "[8, 5, 3, 3]", "[2, 6, 12, 18]", "Cin"});
}

TEST(Errors, ConvBadKernelDilationAndBias) {
  Tensor x = Tensor::zeros(ctx(), {1, 2, 5, 5});
  expect_error([&] { ops::conv2d(x, Tensor::zeros(ctx(), {3, 2, 5, 5}), {}, 1); }, {"conv2d", "[3, 2, 5, 5]"});
  expect_error([&] { ops::conv2d(x, Tensor::zeros(ctx(), {3, 2, 3, 3}), {}, 0); }, {"conv2d", "dilation"});
  expect_error(
      [&] {
        ops::conv2d(x, Tensor::zeros(ctx(), {3, 2, 3, 3}), Tensor::zeros(ctx(), {4}), 1);
      },
      {"conv2d", "bias", "[4]", "[3]"});
}

TEST(Errors, WrongRank) {
  Tensor x = Tensor::zeros(ctx(), {6, 12, 18});
  expect_error([&] { ops::conv2d(x, Tensor::zeros(ctx(), {8, 6, 3, 3}), {}, 1); }, {"conv2d", "rank 4", "[6, 12, 18]"});
  expect_error([&] { ops::spatial_softmax(x); }, {"spatial_softmax", "rank 4"});
}

TEST(Errors, WrongDtype) {
  std::vector<std::int32_t> ints(12, 1);
  Tensor i = Tensor::from_ints(ctx(), {1, 3, 2, 2}, ints);
  expect_error([&] { ops::leaky_relu(i, 0.1f); }, {"leaky_relu", "float32", "int32"});
  expect_error([&] { ops::conv2d(i, Tensor::zeros(ctx(), {1, 3, 3, 3}), {}, 1); }, {"conv2d", "float32"});
  expect_error([&] { i.download(); }, {"download_ints"});
  EXPECT_EQ(i.download_ints(), ints);
}

TEST(Errors, MismatchedElementwiseAndConcatShapes) {
  expect_error(
      [&] {
        ops::add(Tensor::zeros(ctx(), {2, 3}), Tensor::zeros(ctx(), {3, 2}));
      },
      {"add", "[2, 3]", "[3, 2]"});
  expect_error(
      [&] {
        ops::concat_channels({Tensor::zeros(ctx(), {1, 2, 4, 4}), Tensor::zeros(ctx(), {1, 2, 4, 5})});
      },
      {"concat_channels", "[1, 2, 4, 5]", "N, H and W"});
}

TEST(Errors, BatchNormParameterShapes) {
  ops::BatchNormArgs a{Tensor(), Tensor::zeros(ctx(), {3}), Tensor::zeros(ctx(), {4}), Tensor::zeros(ctx(), {4})};
  Tensor x = Tensor::zeros(ctx(), {2, 4, 3, 3});
  expect_error([&] { ops::batch_norm_train(x, a, Tensor::empty(ctx(), x.shape())); },
               {"batch_norm_train", "beta", "[3]", "[4]"});
}

TEST(Errors, TensorFromAnotherContext) {
  Context other;
  Tensor a = Tensor::zeros(ctx(), {4});
  Tensor b = Tensor::zeros(other, {4});
  expect_error([&] { ops::add(a, b); }, {"add", "another Context"});
}

TEST(Errors, TensorViewsAndTransfers) {
  Tensor t = Tensor::zeros(ctx(), {3, 4});
  expect_error([&] { t.slice(2, 2); }, {"slice", "[3, 4]"});
  expect_error([&] { t.reshape({5, 2}); }, {"reshape", "[3, 4]", "[5, 2]"});
  expect_error([&] { t.upload(std::vector<float>(5)); }, {"upload", "5", "[3, 4]"});
  expect_error([&] { Tensor().download(); }, {"undefined"});
  expect_error([&] { Shape({1, 2, 3, 4, 5}); }, {"rank 5"});
}

TEST(Errors, UnknownDeviceSelector) {
  expect_error([&] { Context c({"no-such-gpu-xyz"}); }, {"no-such-gpu-xyz", "matches no Vulkan device"});
  expect_error([&] { Context c({"99"}); }, {"99", "matches no Vulkan device"});
}

}  // namespace
}  // namespace kp::test
