// The device's fp32 FMA throughput, measured with shaders/fma_peak.comp: the yardstick that
// kernel benchmarks report their GFLOP/s against.
#pragma once

#include "engine/context.h"

namespace kp {

struct PeakResult {
  double gflops = 0;          // best of the repetitions
  double ms = 0;              // device time of the best repetition
  bool device_timed = false;  // timestamps (true) or host wall time (false)
};

PeakResult measure_fma_peak(Context& ctx, int repetitions = 5);

}  // namespace kp
