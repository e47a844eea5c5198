// The FMA-peak kernel that benchmarks measure against: its result against a CPU reference of the
// same FMA chains (so the timing runs real work), and the measurement's plausibility.
#include <cmath>

#include "engine/ops/launch.h"
#include "engine/peak.h"
#include "tests/engine/test_util.h"

namespace kp::test {
namespace {

struct Push {
  std::uint64_t o;
  std::uint32_t iterations;
  float a, b;
};

// What fma_peak.comp computes for invocation i: `chains` vec4 chains s = fma(s, a, b), summed.
double reference(std::uint32_t i, int chains, std::uint32_t iterations, float pa, float pb) {
  const float a[4] = {pa, pa + 1e-4f, pa + 2e-4f, pa + 3e-4f}, b[4] = {pb, pb + 1e-5f, pb + 2e-5f, pb + 3e-5f};
  double total = 0;
  for (int c = 0; c < chains; ++c)
    for (int l = 0; l < 4; ++l) {
      float s = static_cast<float>(i) * 1e-9f + 0.01f * static_cast<float>(c) + 1e-3f * static_cast<float>(l);
      for (std::uint32_t k = 0; k < iterations; ++k) s = std::fma(s, a[l], b[l]);
      total += s;
    }
  return total;
}

TEST(FmaPeak, TheKernelComputesItsChains) {
  const int chains = 8;
  const std::uint32_t local = 64, groups = 3, iterations = 300;
  Tensor out = poisoned({static_cast<std::int64_t>(local * groups)});
  const Push p{out.address(), iterations, 0.97f, 0.02f};
  ops::Accesses acc;
  acc.write(out);
  ops::launch(ctx(), ctx().kernel("fma_peak", {local, 1, 1}, {chains}), p, ctx().grid(groups), acc, "fma_peak");
  const std::vector<float> got = out.download();
  for (std::uint32_t i = 0; i < local * groups; ++i) {
    const double want = reference(i, chains, iterations, p.a, p.b);
    EXPECT_NEAR(got[i], want, 1e-4 * std::abs(want)) << "invocation " << i;
  }
}

TEST(FmaPeak, MeasuresAPlausibleRate) {
  const PeakResult r = measure_fma_peak(ctx(), 2);
  EXPECT_TRUE(std::isfinite(r.gflops));
  EXPECT_GT(r.gflops, 0.1) << "even a software device does more than 0.1 GFLOP/s";
  EXPECT_LT(r.gflops, 1e6) << "no device does a PFLOP/s of fp32 FMA";
  EXPECT_GT(r.ms, 0);
}

}  // namespace
}  // namespace kp::test
