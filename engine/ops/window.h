// Spatial windows of NCHW tensors (shaders/window.comp): a crop and its backward.
#pragma once

#include "engine/ops/launch.h"

namespace kp::ops {

// A window of an image: rows [top, top + h) and columns [left, left + w).
struct Window {
  std::int64_t top = 0, left = 0, h = 0, w = 0;
};

// x[:, :, window]: [N, C, h, w].
Tensor crop_spatial(const Tensor& x, const Window& window);
// dst[:, :, dst_top + y, dst_left + x] (+)= src[:, :, from.top + y, from.left + x] for y < from.h,
// x < from.w. Both windows must lie inside their tensors.
void copy_window(const Tensor& src, const Window& from, const Out& dst, std::int64_t dst_top, std::int64_t dst_left);

}  // namespace kp::ops
