// Pixels of feature maps gathered at per-sample pixel indices (shaders/gather.comp): the per-point
// features of a network that works on points seen in an image (DenseFusion's colour embedding at
// each depth point's pixel), and the backward that adds the points' gradients back to their pixels.
#pragma once

#include "engine/ops/launch.h"

namespace kp::ops {

// x [N, C, H, W], idx [N, P] int32 flat pixel indices (row * W + column) -> [N, C, 1, P]. An index
// outside [0, H*W) gathers 0 (a padding point).
Tensor gather_pixels(const Tensor& x, const Tensor& idx);
// dx [N, C, H, W] (+)= the sum of dy [N, C, 1, P] over the points at each pixel; pixels no point
// names get 0 (or keep their value when accumulating). Deterministic: duplicates are summed in
// point order.
void gather_pixels_backward(const Tensor& idx, const Tensor& dy, const Out& dx);

}  // namespace kp::ops
