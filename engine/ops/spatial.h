// Per-channel maps of [N, C, H, W] tensors: spatial softmax and the integral head's
// expectations (shaders/softmax.comp, integral.comp; expect_map uses the row reductions).
#pragma once

#include "engine/ops/launch.h"

namespace kp::ops {

// Softmax over the H*W pixels of each (n, c) map.
Tensor spatial_softmax(const Tensor& x);
// dx (+)= y * (dy - sum(dy * y)), y the forward's output.
void spatial_softmax_backward(const Tensor& y, const Tensor& dy, const Out& dx);

// Expected pixel coordinate under each probability map: [N, C, 2] = (sum p*x, sum p*y), x the
// column and y the row index.
Tensor expect_grid(const Tensor& prob);
void expect_grid_backward(const Tensor& duv, const Out& dprob);

// Expected value of map m under probability map p, per (n, c): [N, C].
Tensor expect_map(const Tensor& prob, const Tensor& m);
// dprob (+)= de * m, dm (+)= de * prob (either may be undefined).
void expect_map_backward(const Tensor& prob, const Tensor& m, const Tensor& de, const Out& dprob, const Out& dm);

}  // namespace kp::ops
