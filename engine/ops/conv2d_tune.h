// Per-shape autotuning of the convolution kernels: each candidate variant is timed on the device
// (device timestamps) on random data of the layer's shape, and the fastest is stored in the
// context's tuning cache, where conv2d picks it up whenever no variant is forced.
#pragma once

#include "engine/ops/conv2d.h"

namespace kp::ops {

// The cache key of a forward (or backward-data) launch and of a weight-gradient launch.
std::string conv2d_forward_key(std::int64_t n, std::int64_t cin, std::int64_t cout, std::int64_t h, std::int64_t w,
                               int k, int dilation, bool fused);
std::string conv2d_weight_key(std::int64_t n, std::int64_t cin, std::int64_t cout, std::int64_t h, std::int64_t w,
                              int k, int dilation);

struct TuneResult {
  std::string key;
  double best_ms = 0, default_ms = 0;
  std::vector<int> choice;  // the chosen variant's fields
};

// Tunes the forward (fused or not), backward data (the forward with Cin and Cout swapped) and,
// with `backward`, the weight gradient of a layer x [n, cin, h, w], w [cout, cin, k, k].
// Already tuned shapes are skipped. Flushes the context's stream.
std::vector<TuneResult> tune_conv2d(Context& ctx, const Shape& x, const Shape& w, int dilation, bool fused,
                                    bool backward);

}  // namespace kp::ops
