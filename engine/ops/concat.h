// Channel concatenation of NCHW tensors (shaders/concat.comp).
#pragma once

#include <vector>

#include "engine/ops/launch.h"

namespace kp::ops {

// [N, C1 + C2 + ..., H, W] from tensors of equal N, H, W.
Tensor concat_channels(const std::vector<Tensor>& parts);
// dst[:, dst_c0 + c] (+)= src[:, src_c0 + c] for c < count: concat's forward and backward (split).
void copy_channels(const Tensor& src, std::int64_t src_c0, const Out& dst, std::int64_t dst_c0, std::int64_t count);

}  // namespace kp::ops
