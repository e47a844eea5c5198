// Differentiable functions on Vars: each computes its forward with the GPU ops (engine/ops/) and,
// when an input requires a gradient, records its backward on the tape. Forward and backward of
// one function sit side by side in functional.cpp.
#pragma once

#include <vector>

#include "engine/autograd.h"
#include "engine/ops/batchnorm.h"
#include "engine/ops/window.h"

namespace kp::fn {

// bias may be null.
Var conv2d(Tape& tape, const Var& x, const Var& w, const Var& bias, int dilation);

struct BatchNormState {
  Tensor running_mean, running_var;  // [C], updated in training mode
  float momentum = 0.999f;
  float eps = 1e-8f;
  Collective* sync = nullptr;  // synchronized over these ranks (ops::BatchNormArgs::sync)
};
// The op-level arguments of a batch norm with these parameters (gamma may be null).
ops::BatchNormArgs batch_norm_args(const Var& gamma, const Var& beta, const BatchNormState& state);
// gamma may be null (centre only, the reference model's setting).
Var batch_norm(Tape& tape, const Var& x, const Var& gamma, const Var& beta, BatchNormState& state, bool training);

// Batch norm then leaky ReLU, written over x's own tensor, for training memory (in-place
// activated batch norm): the step keeps one tensor per layer instead of three, and the backward
// recovers the batch norm's input from the output (ops::batch_norm_input_from_output; slope > 0
// keeps the activation invertible). x must have no other use: its value becomes the output.
Var batch_norm_leaky_relu_inplace(Tape& tape, const Var& x, const Var& gamma, const Var& beta, BatchNormState& state,
                                  bool training, float slope);

Var leaky_relu(Tape& tape, const Var& x, float slope);
Var concat_channels(Tape& tape, const std::vector<Var>& parts);
Var spatial_softmax(Tape& tape, const Var& x);
Var expect_grid(Tape& tape, const Var& prob);               // [N, C, 2]
Var expect_map(Tape& tape, const Var& prob, const Var& m);  // [N, C]
Var spatial_mean(Tape& tape, const Var& x);                 // [N, C]

// Points x [B, K, 3] through homogeneous maps m [B, V, 4, 4] (data, not trained) with the
// perspective divide: [B, V, K, 2].
Var project_points(Tape& tape, const Tensor& m, const Var& x);
// Pixels of x [N, C, H, W] at flat pixel indices idx [N, P] (int32 data, not trained):
// [N, C, 1, P]; an index outside the map gathers 0. The gradient adds back to the pixels.
Var gather_pixels(Tape& tape, const Var& x, const Tensor& idx);
// Minimum of each row of [R, L]: [R]; the gradient goes to the first minimum.
Var row_min(Tape& tape, const Var& x);
// Sum of each run of `len` consecutive elements: [numel / len].
Var row_sum(Tape& tape, const Var& x, std::int64_t len);
// y = x * scale[c] + shift[c] on [N, C, H, W] with constant scale and shift.
Var channel_affine(Tape& tape, const Var& x, const std::vector<float>& scale, const std::vector<float>& shift);
// Channels [c0, c0 + count) of [N, C, H, W].
Var slice_channels(Tape& tape, const Var& x, std::int64_t c0, std::int64_t count);
// Rows [top, top + h) and columns [left, left + w) of [N, C, H, W].
Var crop_spatial(Tape& tape, const Var& x, const ops::Window& window);
// [A, B] -> [A, copies, B]: every row repeated.
Var tile(Tape& tape, const Var& x, std::int64_t copies);
// The same tensor with another shape (a view; the gradient is reshaped back).
Var reshape(Tape& tape, const Var& x, const Shape& shape);

Var add(Tape& tape, const Var& a, const Var& b);
Var sub(Tape& tape, const Var& a, const Var& b);
Var mul(Tape& tape, const Var& a, const Var& b);
Var scale(Tape& tape, const Var& a, float alpha);
Var sum(Tape& tape, const Var& x);          // [1]
Var sum_squares(Tape& tape, const Var& x);  // [1]

}  // namespace kp::fn
