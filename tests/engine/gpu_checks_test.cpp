// What lavapipe forgives and a GPU does not, checked on lavapipe (engine/stream.h, context.h):
//  - the race check refuses a launch whose push constants address a live tensor its access list
//    leaves out, naming the op; declared, the same launch runs and is right;
//  - with device memory unmapped (a discrete GPU's path) every upload and download goes through
//    staging and gives the same bytes, also while recorded commands still use the tensor, and
//    several downloads share one submit;
//  - the fault hooks (KEYPOSE_INJECT_VK, set by the CTest entries engine.fault_*): a lost device or
//    a timed-out submit leaves the context dead, every later call saying so; out of device
//    memory is retried once after freeing the pool's empty blocks.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "engine/ops/launch.h"
#include "engine/ops/pointwise.h"
#include "tests/engine/test_util.h"
#include "tests/expect_error.h"

namespace kp::test {
namespace {

// The elementwise kernel's push constants (engine/ops/pointwise.cpp): o = alpha a + beta b.
struct AxpbyPush {
  std::uint64_t a, b, o;
  std::uint32_t n;
  float alpha, beta;
  std::uint32_t accumulate;
};

void axpby_launch(Context& c, const Tensor& a, const Tensor& b, const Tensor& o, bool declare_b) {
  const AxpbyPush p{ops::addr(a), ops::addr(b), ops::addr(o), static_cast<std::uint32_t>(a.numel()), 2.0f, 3.0f, 0};
  ops::Accesses acc;
  acc.read(a).write(o);
  if (declare_b) acc.read(b);
  ops::launch_1d(c, "elementwise", {0}, p, static_cast<std::uint64_t>(a.numel()), acc, "axpby_under_test");
}

TEST(RaceCheck, RefusesAnAddressMissingFromTheAccessesAndNamesTheOp) {
  Context c(ContextOptions{.poison_new_tensors = true, .race_check = true});
  const std::vector<float> av = random_values(1000), bv = random_values(1000);
  Tensor a = Tensor::from(c, {1000}, av), b = Tensor::from(c, {1000}, bv), o = Tensor::empty(c, {1000});
  expect_error([&] { axpby_launch(c, a, b, o, false); },
               {"axpby_under_test", "the address of a tensor the launch does not declare", "Accesses"});
  axpby_launch(c, a, b, o, true);
  const std::vector<float> got = o.download();
  for (std::size_t i = 0; i < got.size(); ++i) ASSERT_NEAR(got[i], 2 * av[i] + 3 * bv[i], 1e-5) << i;
}

TEST(DiscreteMemory, UploadsAndDownloadsGoThroughStaging) {
  Context c(ContextOptions{.poison_new_tensors = true, .unmapped_device_memory = true});
  const std::vector<float> v = random_values(100000);
  Tensor t = Tensor::from(c, {100000}, v);
  EXPECT_EQ(t.storage()->mapped(), nullptr) << "device memory mapped although unmapped_device_memory is set";
  EXPECT_EQ(t.download(), v);
  // Written while a recorded command still reads it: the upload is a copy after that command.
  Tensor doubled = ops::scale(t, 2.0f);
  const std::vector<float> w = random_values(100000);
  t.upload(w);
  Tensor sum = ops::add(doubled, t);
  const std::vector<float> got = sum.download();
  for (std::size_t i = 0; i < got.size(); i += 997) ASSERT_NEAR(got[i], 2 * v[i] + w[i], 1e-5) << i;
  // Several results of one step in one submit: the copies out join the recorded work.
  Tensor a = ops::scale(t, 3.0f), b = ops::scale(t, -1.0f);
  const auto before = c.stream().submits();
  const std::vector<Tensor> both{a, b};
  const auto all = Tensor::download_all(both);
  EXPECT_EQ(c.stream().submits(), before + 1);
  for (std::size_t i = 0; i < w.size(); i += 997) {
    ASSERT_EQ(all[0][i], 3 * w[i]) << i;
    ASSERT_EQ(all[1][i], -w[i]) << i;
  }
}

// A recording split into submits every few commands (what the watchdog budget does on a GPU)
// computes the same, bit for bit, as one submit.
TEST(SubmitSplit, SplitRecordingsGiveTheSameResults) {
  const std::vector<float> xv = random_values(5000), yv = random_values(5000);
  auto chain = [&](Context& c) {
    Tensor x = Tensor::from(c, {5000}, xv), y = Tensor::from(c, {5000}, yv);
    for (int i = 0; i < 40; ++i) {
      Tensor next = Tensor::empty(c, {5000});
      ops::axpby(x, 0.9f, y, 0.1f * static_cast<float>(i % 3 + 1), {next});
      x = next;
    }
    return x.download();
  };
  Context whole(ContextOptions{.poison_new_tensors = true});
  Context split(ContextOptions{.poison_new_tensors = true});
  split.stream().set_split_after(7);
  const auto before = split.stream().submits();
  EXPECT_EQ(chain(split), chain(whole));
  EXPECT_GE(split.stream().submits() - before, 40u / 7) << "the recording was not split";
}

// The fault tests run only in their CTest entries, which set KEYPOSE_INJECT_VK for the process.
bool injecting(const char* expected) {
  const char* e = std::getenv("KEYPOSE_INJECT_VK");
  return e && std::string(e) == expected;
}

// A step: an upload, an op, a download (one submit each for the upload-free path).
void step(Context& c) {
  Tensor a = Tensor::from(c, {256}, random_values(256));
  (void)ops::scale(a, 2.0f).download();
}

TEST(Faults, DeviceLostLeavesTheContextDead) {
  if (!injecting("vkQueueSubmit=VK_ERROR_DEVICE_LOST@3")) GTEST_SKIP() << "run by engine.fault_device_lost";
  auto c = std::make_unique<Context>(ContextOptions{});
  step(*c);
  step(*c);
  expect_error([&] { step(*c); }, {"the GPU was lost", "VK_ERROR_DEVICE_LOST"});
  EXPECT_FALSE(c->stream().dead().empty());
  expect_error([&] { step(*c); }, {"unusable since an earlier fault", "VK_ERROR_DEVICE_LOST"});
  expect_error([&] { (void)Tensor::empty(*c, {16}); }, {"unusable since an earlier fault"});
  c.reset();  // teardown waits for the device and does not throw
}

TEST(Faults, TimeoutLeavesTheContextDead) {
  if (!injecting("vkWaitForFences=VK_TIMEOUT@2")) GTEST_SKIP() << "run by engine.fault_timeout";
  auto c = std::make_unique<Context>(ContextOptions{});
  step(*c);
  expect_error([&] { step(*c); }, {"did not finish the submitted work", "VK_TIMEOUT", "KEYPOSE_GPU_TIMEOUT_S"});
  expect_error([&] { step(*c); }, {"unusable since an earlier fault", "VK_TIMEOUT"});
  c.reset();
}

TEST(Faults, OutOfDeviceMemoryIsRetriedOnceThenReportedWithSizes) {
  if (!injecting("vkAllocateMemory=VK_ERROR_OUT_OF_DEVICE_MEMORY@2,vkAllocateMemory=VK_ERROR_OUT_OF_DEVICE_MEMORY@4+"))
    GTEST_SKIP() << "run by engine.fault_out_of_memory";
  Context c(ContextOptions{});
  // Allocation 1: the first 64 MiB block. Allocation 2 fails, the retry (3) succeeds: a 100 MiB
  // tensor gets its block.
  Tensor small = Tensor::zeros(c, {1024});
  Tensor big = Tensor::zeros(c, {25 << 20});
  EXPECT_EQ(big.download()[12345], 0.0f);
  // From allocation 4 on every one fails: the retry too, and the error gives the sizes.
  expect_error([&] { (void)Tensor::zeros(c, {30 << 20}); },
               {"out of device memory", "MiB", "VK_ERROR_OUT_OF_DEVICE_MEMORY"});
  EXPECT_EQ(small.download()[0], 0.0f) << "the context stays usable after an out-of-memory error";
}

}  // namespace
}  // namespace kp::test
