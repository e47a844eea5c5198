// The FMA-peak kernel that benchmarks measure against: its result against a CPU reference of the
// same FMA chains (so the timing runs real work), and the measurement's plausibility.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <string>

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

// What the CPU under a software device (lavapipe) can do at most and at least, from its own
// figures: logical cores (or lavapipe's threads, when fewer), the clock /proc/cpuinfo lists, the widest FMA its flags
// name (AVX-512: 2 x 16 lanes x 2 flops per cycle; AVX2 + FMA: 2 x 8 x 2; else 2 x 4 x 2).
struct CpuFigures {
  int cores = 0;
  double ghz = 0;
  int flops_per_cycle = 0;
};
std::optional<CpuFigures> cpu_figures() {
  std::ifstream in("/proc/cpuinfo");
  CpuFigures f;
  std::string line;
  bool avx512 = false, avx2 = false, fma = false;
  while (std::getline(in, line)) {
    if (line.rfind("processor", 0) == 0) ++f.cores;
    if (line.rfind("cpu MHz", 0) == 0) f.ghz = std::max(f.ghz, std::stod(line.substr(line.find(':') + 1)) / 1000);
    if (line.rfind("flags", 0) == 0) {
      avx512 = avx512 || line.find(" avx512f") != std::string::npos;
      avx2 = avx2 || line.find(" avx2") != std::string::npos;
      fma = fma || line.find(" fma") != std::string::npos;
    }
  }
  if (f.cores == 0 || f.ghz <= 0) return std::nullopt;
  // lavapipe runs LP_NUM_THREADS threads when it is set (scripts/test.sh sets 1 per test).
  if (const char* threads = std::getenv("LP_NUM_THREADS"); threads && std::atoi(threads) > 0)
    f.cores = std::min(f.cores, std::atoi(threads));
  f.flops_per_cycle = avx512 ? 64 : (avx2 && fma) ? 32 : 16;
  return f;
}

// On a software device the rate must lie between a floor that any vectorised kernel beats, on a
// machine busy with a second test (one 128-bit FMA every other cycle per core: 4 flops), and the
// CPU's own peak with room for boost clocks above the listed one (2x). Here: 2 cores at 2.1 GHz
// with AVX-512, so 16.8 to 538 GFLOP/s; measured about 110. Mutation: a kernel 10 times slower
// (one FMA chain instead of eight) fails the floor; the old bounds (0.1 to 1e6) passed it. On a
// GPU only the loose bounds hold (the test cannot know its clocks). A peak is the best of several
// tries: on a shared machine (CI beside the demo's training, a virtual machine's stolen cycles)
// one short measurement can land in a stall, so up to five rounds are taken until one clears the
// floor (stop 48's CI failed the floor once; no round makes a 10x slower kernel fast).
TEST(FmaPeak, MeasuresARateTheDeviceCanReach) {
  const std::optional<CpuFigures> cpu = cpu_figures();
  const bool software = ctx().info().type == "CPU" && cpu;
  const double floor = software ? 4 * cpu->cores * cpu->ghz : 0.1;
  PeakResult r = measure_fma_peak(ctx(), 2);
  for (int round = 1; round < 5 && r.gflops <= floor; ++round) {
    const PeakResult again = measure_fma_peak(ctx(), 4);
    if (again.gflops > r.gflops) r = again;
  }
  ASSERT_TRUE(std::isfinite(r.gflops));
  EXPECT_GT(r.ms, 0);
  if (software) {
    const double clock = cpu->cores * cpu->ghz;
    EXPECT_GT(r.gflops, floor) << cpu->cores << " cores at " << cpu->ghz << " GHz";
    EXPECT_LT(r.gflops, 2 * clock * cpu->flops_per_cycle)
        << cpu->cores << " cores at " << cpu->ghz << " GHz, " << cpu->flops_per_cycle << " flops per cycle";
  } else {
    EXPECT_GT(r.gflops, floor) << "even a software device does more than 0.1 GFLOP/s";
    EXPECT_LT(r.gflops, 1e6) << "no device does a PFLOP/s of fp32 FMA";
  }
}

}  // namespace
}  // namespace kp::test
