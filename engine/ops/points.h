// Projection of point sets through 4x4 homogeneous maps with the perspective divide
// (shaders/project_points.comp): out[b, v, k] = (h0/h3, h1/h3), h = M[b, v] (x[b, k], 1).
#pragma once

#include "engine/ops/launch.h"

namespace kp::ops {

// m [B, V, 4, 4], x [B, K, 3] -> [B, V, K, 2].
Tensor project_points(const Tensor& m, const Tensor& x);
// dx [B, K, 3] (+)= d(out)/dx^T g, g [B, V, K, 2]. (The maps are data, not trained: no dM.)
void project_points_backward(const Tensor& m, const Tensor& x, const Tensor& g, const Out& dx);

}  // namespace kp::ops
