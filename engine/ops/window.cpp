#include "engine/ops/window.h"

namespace kp::ops {

namespace {
struct Push {
  std::uint64_t src, dst;
  std::uint32_t planes, h, w, src_h, src_w, src_top, src_left, dst_h, dst_w, dst_top, dst_left, accumulate;
};

bool inside(std::int64_t top, std::int64_t left, std::int64_t h, std::int64_t w, const Tensor& t) {
  return h >= 1 && w >= 1 && top >= 0 && left >= 0 && top + h <= t.dim(2) && left + w <= t.dim(3);
}
}  // namespace

void copy_window(const Tensor& src, const Window& from, const Out& dst, std::int64_t dst_top, std::int64_t dst_left) {
  const char* op = "copy_window";
  Context& ctx = common_context(op, {{"src", &src}, {"dst", &dst.t}});
  require_rank(op, "src", src, 4);
  require_rank(op, "dst", dst.t, 4);
  KP_REQUIRE(src.dim(0) == dst.t.dim(0) && src.dim(1) == dst.t.dim(1), op, ": src ", src.shape().str(), " and dst ",
             dst.t.shape().str(), " differ in N or C");
  KP_REQUIRE(inside(from.top, from.left, from.h, from.w, src), op, ": the ", from.h, "x", from.w, " window at (",
             from.top, ", ", from.left, ") is not inside src ", src.shape().str());
  KP_REQUIRE(inside(dst_top, dst_left, from.h, from.w, dst.t), op, ": the ", from.h, "x", from.w, " window at (",
             dst_top, ", ", dst_left, ") is not inside dst ", dst.t.shape().str());
  const std::int64_t planes = src.dim(0) * src.dim(1);
  if (!dst.accumulate) {  // a copy command, row by row: far cheaper than a kernel on lavapipe
    std::vector<VkBufferCopy> rows;
    rows.reserve(static_cast<std::size_t>(planes * from.h));
    const VkDeviceSize bytes = static_cast<VkDeviceSize>(from.w) * 4;
    for (std::int64_t plane = 0; plane < planes; ++plane)
      for (std::int64_t y = 0; y < from.h; ++y)
        rows.push_back({src.byte_offset() + static_cast<VkDeviceSize>(
                                                ((plane * src.dim(2) + from.top + y) * src.dim(3) + from.left) * 4),
                        dst.t.byte_offset() + static_cast<VkDeviceSize>(
                                                  ((plane * dst.t.dim(2) + dst_top + y) * dst.t.dim(3) + dst_left) * 4),
                        bytes});
    ctx.stream().copy(src.storage(), dst.t.storage(), std::move(rows));
    return;
  }
  const Push p{addr(src),          addr(dst.t),           u32(op, planes),       u32(op, from.h),
               u32(op, from.w),    u32(op, src.dim(2)),   u32(op, src.dim(3)),   u32(op, from.top),
               u32(op, from.left), u32(op, dst.t.dim(2)), u32(op, dst.t.dim(3)), u32(op, dst_top),
               u32(op, dst_left),  dst.accumulate};
  Accesses acc;
  acc.read(src).write(dst.t);
  if (dst.accumulate) acc.read(dst.t);
  launch_1d(ctx, "window", {}, p, static_cast<std::uint64_t>(planes * from.h * from.w), acc, op);
}

Tensor crop_spatial(const Tensor& x, const Window& window) {
  require_rank("crop_spatial", "x", x, 4);
  Tensor out = Tensor::empty(x.ctx(), {x.dim(0), x.dim(1), window.h, window.w});
  copy_window(x, window, {out}, 0, 0);
  return out;
}

}  // namespace kp::ops
