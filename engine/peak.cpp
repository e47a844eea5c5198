#include "engine/peak.h"

#include <algorithm>

#include "engine/ops/launch.h"

namespace kp {

namespace {
// Independent FMA chains per invocation: enough to hide FMA latency, few enough that the compiler
// keeps them in registers (on lavapipe, 48 or more chains spill and the timing stops scaling with
// the iteration count).
constexpr int kChains = 32;
struct Push {
  std::uint64_t o;
  std::uint32_t iterations;
  float a, b;
};
}  // namespace

PeakResult measure_fma_peak(Context& ctx, int repetitions) {
  // Enough invocations to fill any GPU, enough iterations that launch overhead is noise; scaled
  // down on CPU devices so that one run takes tens of milliseconds there.
  const bool cpu = ctx.info().type == "CPU";
  const std::uint32_t local = 64;
  const std::uint64_t groups = cpu ? 64 : 16384;
  const std::uint32_t iterations = cpu ? 4096 : 1024;
  Tensor out = Tensor::empty(ctx, {static_cast<std::int64_t>(groups * local)});
  Push p{out.address(), iterations, 0.999f, 0.001f};
  const double flops = 2.0 * 4.0 * kChains * iterations * static_cast<double>(groups * local);
  const auto& kernel = ctx.kernel("fma_peak", {local, 1, 1}, {kChains});
  ops::Accesses acc;
  acc.write(out);
  PeakResult best;
  const bool was = ctx.stream().profiling();
  ctx.flush();
  ctx.stream().set_profiling(true);
  for (int r = 0; r < repetitions + 1; ++r) {  // the first run warms up (pipeline compile, clocks)
    ops::launch(ctx, kernel, p, ctx.grid(groups), acc, "fma_peak");
    ctx.flush();
    const auto& prof = ctx.stream().last_profile();
    const bool timed = !prof.empty();
    const double ms = timed ? prof.back().ms : ctx.stream().last_submit_ms();
    if (r == 0) continue;
    const double gflops = flops / (ms * 1e6);
    if (gflops > best.gflops) best = {gflops, ms, timed};
  }
  ctx.stream().set_profiling(was);
  return best;
}

}  // namespace kp
