// Reductions (shaders/reduce_rows.comp, reduce_leading.comp) and the broadcasts that are their
// backward (shaders/broadcast.comp).
#pragma once

#include "engine/ops/launch.h"

namespace kp::ops {

enum class RowReduce : std::int32_t {
  sum = 0,               // a
  dot = 1,               // a*b
  sum_squares = 2,       // a*a
  centered_squares = 3,  // (a - m[r % channels])^2
  centered_dot = 4,      // (a - m[r % channels]) * b
};

// out[r] (+)= scale * sum_{l < len} f(a[r*len + l], ...) for r < rows; out has `rows` elements.
// a (and b) are read as flat arrays of rows*len elements (the last row may be cut at a.numel()).
void reduce_rows(RowReduce mode, const Tensor& a, const Tensor& b, const Tensor& m, std::int64_t len,
                 std::int64_t channels, float scale, const Out& out);
// out[j] (+)= scale * sum_k a[k*M + j], a read as [K, M] with M = out.numel().
void reduce_leading(const Tensor& a, float scale, const Out& out);

// Whole-tensor reductions to a [1] tensor.
Tensor sum(const Tensor& x);
Tensor sum_squares(const Tensor& x);
void sum_into(RowReduce mode, const Tensor& x, float scale, const Out& out);

// Per-channel sum of an NCHW tensor: [C].
Tensor channel_sum(const Tensor& x);
void channel_reduce(RowReduce mode, const Tensor& x, const Tensor& b, const Tensor& m, const Out& out);

// Mean over H, W of [N, C, H, W]: [N, C]; and its backward dx (+)= dy / (H*W).
Tensor spatial_mean(const Tensor& x);
void spatial_mean_backward(const Tensor& dy, const Out& dx);

// Minimum of each row of x [R, L]: values [R] and the int32 position of the first minimum [R];
// its backward sends g[r] to that position (dx (+)= g at arg, 0 elsewhere).
struct RowMin {
  Tensor value, arg;
};
RowMin row_min(const Tensor& x);
void row_min_backward(const RowMin& m, const Tensor& g, const Out& dx);

// out[i] (+)= alpha * s[i / len] * (a ? a[i] : 1).
void broadcast_rows(const Tensor& s, const Tensor& a, std::int64_t len, float alpha, const Out& out);

}  // namespace kp::ops
