// Elementwise ops, leaky ReLU, channel concat, reductions and the spatial (integral head) ops:
// GPU against the reference on fresh random inputs at odd and model sizes, and the references'
// gradients against finite differences.
#include "engine/ops/pointwise.h"
#include "engine/ops/concat.h"
#include "engine/ops/reduce.h"
#include "engine/ops/spatial.h"
#include "engine/ops/window.h"
#include "tests/engine/test_util.h"

namespace kp::test {
namespace {

const Shape kShapes[] = {{1, 3, 5, 7}, {3, 2, 33, 17}, {1, 4, 120, 180}, {3, 2, 120, 180}};

class Pointwise : public ::testing::TestWithParam<Shape> {};

TEST_P(Pointwise, ElementwiseOpsMatchReference) {
  const Shape s = GetParam();
  const auto a = random_array(s), b = random_array(s), dy = random_array(s);
  const Tensor ta = to_device(a), tb = to_device(b);
  // a x + b y: two products and a sum, within gamma(2) of |a x| + |b y|; one product alone (mul,
  // scale, leaky ReLU) is correctly rounded.
  const auto both = ref::axpby(abs(a), 1, abs(b), 1);
  EXPECT_FP32(ops::add(ta, tb), ref::axpby(a, 1, b, 1), sums(2, both));
  EXPECT_FP32(ops::sub(ta, tb), ref::axpby(a, 1, b, -1), sums(2, both));
  const auto prod = ref::mul(a, b), scaled = ref::axpby(a, -2.5, b, 0), leaky = ref::leaky_relu(a, 0.1);
  EXPECT_FP32(ops::mul(ta, tb), prod, rounded(prod));
  EXPECT_FP32(ops::scale(ta, -2.5f), scaled, rounded(scaled));
  // 0.1f is not 0.1: one more rounding.
  EXPECT_FP32(ops::leaky_relu(ta, 0.1f), leaky, rounded(leaky, 2));
  Tensor dx = poisoned(s);
  ops::leaky_relu_backward(ta, to_device(dy), 0.1f, {dx});
  const auto dleaky = ref::leaky_relu_backward(a, dy, 0.1);
  EXPECT_FP32(dx, dleaky, rounded(dleaky, 2));
  // axpby accumulating into an existing tensor.
  Tensor acc = to_device(b);
  ops::axpby(ta, 2.0f, {}, 0.0f, {acc, true});
  EXPECT_FP32(acc, ref::axpby(a, 2, b, 1), sums(2, ref::axpby(abs(a), 2, abs(b), 1)));
}

TEST_P(Pointwise, ReductionsMatchReference) {
  const Shape s = GetParam();
  const auto x = random_array(s);
  const Tensor tx = to_device(x);
  const double n = static_cast<double>(s.numel()), hw = static_cast<double>(s[2] * s[3]);
  auto scalar = [](double v) { return ref::Array({1}, v); };
  EXPECT_FP32(ops::sum(tx), scalar(ref::sum(x)), sums(n, scalar(ref::sum(abs(x)))));
  EXPECT_FP32(ops::sum_squares(tx), scalar(ref::sum_squares(x)), sums(n + 1, scalar(ref::sum_squares(x))));
  EXPECT_FP32(ops::spatial_mean(tx), ref::spatial_mean(x), sums(hw + 1, ref::spatial_mean(abs(x)), fp32::kDivide));
  ref::Array cs({s[1]}), cs_abs({s[1]});
  for (std::int64_t n0 = 0; n0 < s[0]; ++n0)
    for (std::int64_t c = 0; c < s[1]; ++c)
      for (std::int64_t y = 0; y < s[2]; ++y)
        for (std::int64_t z = 0; z < s[3]; ++z) {
          cs.v[static_cast<std::size_t>(c)] += x.at(n0, c, y, z);
          cs_abs.v[static_cast<std::size_t>(c)] += std::abs(x.at(n0, c, y, z));
        }
  EXPECT_FP32(ops::channel_sum(tx), cs, sums(n / static_cast<double>(s[1]), cs_abs));
  const auto dy = random_array({s[0], s[1]});
  Tensor dx = poisoned(s);
  ops::spatial_mean_backward(to_device(dy), {dx});
  const auto back = ref::spatial_mean_backward(dy, s);
  EXPECT_FP32(dx, back, sums(2, abs(back), fp32::kDivide));
}

TEST_P(Pointwise, SpatialSoftmaxAndIntegralHeadMatchReference) {
  const Shape s = GetParam();
  const double hw = static_cast<double>(s[2] * s[3]);
  const auto logits = random_array(s, 3.0f), m = random_array(s), dy = random_array(s);
  const Tensor tl = to_device(logits);
  EXPECT_FP32(ops::spatial_softmax(tl), ref::spatial_softmax(logits), spatial_softmax_bound(logits));
  // The kernels after the softmax take its output as their input: the float values the device
  // holds, so that each is checked on exactly what it read.
  const auto p = float_exact(ref::spatial_softmax(logits));
  const Tensor pd = to_device(p);
  Tensor dx = poisoned(s);
  ops::spatial_softmax_backward(pd, to_device(dy), {dx});
  EXPECT_FP32(dx, ref::spatial_softmax_backward(p, dy), spatial_softmax_backward_bound(p, dy));

  EXPECT_FP32(ops::expect_grid(pd), ref::expect_grid(p), sums(hw, ref::expect_grid(p)));
  const auto duv = random_array({s[0], s[1], 2});
  Tensor dp = poisoned(s);
  ops::expect_grid_backward(to_device(duv), {dp});
  EXPECT_FP32(dp, ref::expect_grid_backward(duv, s), sums(2, ref::expect_grid_backward(abs(duv), s)));

  EXPECT_FP32(ops::expect_map(pd, to_device(m)), ref::expect_map(p, m), sums(hw, ref::expect_map(p, abs(m))));
  const auto de = random_array({s[0], s[1]});
  Tensor dpm = poisoned(s), dmm = poisoned(s);
  ops::expect_map_backward(pd, to_device(m), to_device(de), {dpm}, {dmm});
  const auto [rdp, rdm] = ref::expect_map_backward(p, m, de);
  EXPECT_FP32(dpm, rdp, rounded(rdp));
  EXPECT_FP32(dmm, rdm, rounded(rdm));
}

TEST_P(Pointwise, ConcatAndItsBackwardMatchReference) {
  const Shape s = GetParam();
  const auto a = random_array(s), b = random_array({s[0], 5, s[2], s[3]});
  const Tensor out = ops::concat_channels({to_device(a), to_device(b)});
  const auto cat = ref::concat_channels({a, b});
  EXPECT_FP32(out, cat, exact(cat));
  const auto dy = random_array(out.shape());
  const auto parts = ref::concat_channels_backward(dy, {s[1], 5});
  Tensor da = poisoned(s), db = poisoned(b.shape);
  const Tensor tdy = to_device(dy);
  ops::copy_channels(tdy, 0, {da}, 0, s[1]);
  ops::copy_channels(tdy, s[1], {db}, 0, 5);
  EXPECT_FP32(da, parts[0], exact(parts[0]));
  EXPECT_FP32(db, parts[1], exact(parts[1]));
}

// A window of every plane (kept inside for every shape above), and its backward added into a
// gradient that already holds something (the accumulate path) and written into a fresh one.
TEST_P(Pointwise, CropAndItsBackwardMatchReference) {
  const Shape s = GetParam();
  const std::int64_t top = s[2] / 3, left = s[3] / 4, h = std::max<std::int64_t>(1, s[2] - top - s[2] / 5),
                     w = std::max<std::int64_t>(1, s[3] - left - s[3] / 3);
  const auto x = random_array(s);
  const Tensor out = ops::crop_spatial(to_device(x), {top, left, h, w});
  const auto crop = ref::crop_spatial(x, top, left, h, w);
  EXPECT_FP32(out, crop, exact(crop));
  const auto dy = random_array(crop.shape), before = random_array(s);
  const auto placed = ref::crop_spatial_backward(dy, s, top, left);
  const Tensor dx = to_device(before);
  ops::copy_window(to_device(dy), {0, 0, h, w}, {dx, true}, top, left);
  EXPECT_FP32(dx, ref::axpby(before, 1, placed, 1), sums(2, ref::axpby(abs(before), 1, abs(placed), 1)));
  Tensor fresh = poisoned(crop.shape);
  ops::copy_window(to_device(x), {top, left, h, w}, {fresh}, 0, 0);
  EXPECT_FP32(fresh, crop, exact(crop));
  // Windows that leave either tensor are refused, naming the window.
  EXPECT_THROW(ops::crop_spatial(to_device(x), {top, left, s[2], w}), Error);
  EXPECT_THROW(ops::copy_window(to_device(dy), {0, 0, h, w}, {dx, true}, s[2] - h + 1, left), Error);
}

INSTANTIATE_TEST_SUITE_P(Shapes, Pointwise, ::testing::ValuesIn(kShapes), [](const auto& info) {
  const Shape& s = info.param;
  return detail::concat(s[0], "x", s[1], "x", s[2], "x", s[3]);
});

TEST(PointwiseReference, GradientsMatchFiniteDifferences) {
  const Shape s{2, 3, 4, 5};
  const auto x = random_array(s, 2.0f), m = random_array(s), dy = random_array(s);
  EXPECT_LT(gradient_error([](const ref::Array& v) { return ref::leaky_relu(v, 0.1); }, x, dy,
                           ref::leaky_relu_backward(x, dy, 0.1)),
            1e-6);
  const auto p = ref::spatial_softmax(x);
  EXPECT_LT(gradient_error([](const ref::Array& v) { return ref::spatial_softmax(v); }, x, dy,
                           ref::spatial_softmax_backward(p, dy)),
            1e-6);
  const auto duv = random_array({2, 3, 2});
  EXPECT_LT(gradient_error([](const ref::Array& v) { return ref::expect_grid(v); }, p, duv,
                           ref::expect_grid_backward(duv, s)),
            1e-6);
  const auto de = random_array({2, 3});
  const auto [dp, dm] = ref::expect_map_backward(p, m, de);
  EXPECT_LT(gradient_error([&](const ref::Array& v) { return ref::expect_map(v, m); }, p, de, dp), 1e-6);
  EXPECT_LT(gradient_error([&](const ref::Array& v) { return ref::expect_map(p, v); }, m, de, dm), 1e-6);
  EXPECT_LT(gradient_error([](const ref::Array& v) { return ref::spatial_mean(v); }, x, de,
                           ref::spatial_mean_backward(de, s)),
            1e-6);
  const auto b = random_array(s);
  EXPECT_LT(gradient_error([&](const ref::Array& v) { return ref::mul(v, b); }, x, dy, ref::mul(dy, b)), 1e-6);
  // a - 2.5 b: d/da = dy, d/db = -2.5 dy (add, sub and scale are this with other constants).
  EXPECT_LT(gradient_error([&](const ref::Array& v) { return ref::axpby(v, 1, b, -2.5); }, x, dy, dy), 1e-6);
  EXPECT_LT(gradient_error([&](const ref::Array& v) { return ref::axpby(x, 1, v, -2.5); }, b, dy,
                           ref::axpby(dy, -2.5, dy, 0)),
            1e-6);
  const auto dyc = random_array({2, 5, 4, 5});
  const auto other = random_array({2, 2, 4, 5});
  EXPECT_LT(gradient_error(
                [&](const ref::Array& v) {
                  return ref::concat_channels({v, other});
                },
                x, dyc, ref::concat_channels_backward(dyc, {3, 2})[0]),
            1e-6);
  const auto dcrop = random_array({2, 3, 2, 3});
  EXPECT_LT(gradient_error([](const ref::Array& v) { return ref::crop_spatial(v, 1, 2, 2, 3); }, x, dcrop,
                           ref::crop_spatial_backward(dcrop, s, 1, 2)),
            1e-6);
  // sum and sum of squares: d/dx = 1 and 2x.
  const ref::Array one({1}, 1.0);
  ref::Array twice_x = ref::axpby(x, 2, x, 0);
  EXPECT_LT(gradient_error([](const ref::Array& v) { return ref::Array({1}, ref::sum_squares(v)); }, x, one, twice_x),
            1e-6);
  EXPECT_LT(
      gradient_error([](const ref::Array& v) { return ref::Array({1}, ref::sum(v)); }, x, one, ref::Array(s, 1.0)),
      1e-6);
}

}  // namespace
}  // namespace kp::test
