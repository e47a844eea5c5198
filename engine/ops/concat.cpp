#include "engine/ops/concat.h"

namespace kp::ops {

namespace {
struct Push {
  std::uint64_t src, dst;
  std::uint32_t n, count, hw, src_channels, src_c0, dst_channels, dst_c0, accumulate;
};
}  // namespace

void copy_channels(const Tensor& src, std::int64_t src_c0, const Out& dst, std::int64_t dst_c0, std::int64_t count) {
  const char* op = "copy_channels";
  Context& ctx = common_context(op, {{"src", &src}, {"dst", &dst.t}});
  require_rank(op, "src", src, 4);
  require_rank(op, "dst", dst.t, 4);
  KP_REQUIRE(src.dim(0) == dst.t.dim(0) && src.dim(2) == dst.t.dim(2) && src.dim(3) == dst.t.dim(3), op, ": src ",
             src.shape().str(), " and dst ", dst.t.shape().str(), " differ in N, H or W");
  KP_REQUIRE(count >= 0 && src_c0 >= 0 && dst_c0 >= 0 && src_c0 + count <= src.dim(1) && dst_c0 + count <= dst.t.dim(1),
             op, ": channels [", src_c0, ", ", src_c0 + count, ") of src ", src.shape().str(), " to [", dst_c0, ", ",
             dst_c0 + count, ") of dst ", dst.t.shape().str(), " are out of range");
  const std::int64_t hw = src.dim(2) * src.dim(3);
  Push p{addr(src),           addr(dst.t),     u32(op, src.dim(0)),   u32(op, count),  u32(op, hw),
         u32(op, src.dim(1)), u32(op, src_c0), u32(op, dst.t.dim(1)), u32(op, dst_c0), dst.accumulate};
  Accesses acc;
  acc.read(src).write(dst.t);
  if (dst.accumulate) acc.read(dst.t);
  launch_1d(ctx, "concat", {}, p, src.dim(0) * count * hw, acc, op);
}

Tensor concat_channels(const std::vector<Tensor>& parts) {
  const char* op = "concat_channels";
  KP_REQUIRE(!parts.empty(), op, ": no tensors to concatenate");
  std::int64_t channels = 0;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    require_rank(op, "parts[" + std::to_string(i) + "]", parts[i], 4);
    KP_REQUIRE(
        parts[i].dim(0) == parts[0].dim(0) && parts[i].dim(2) == parts[0].dim(2) && parts[i].dim(3) == parts[0].dim(3),
        op, ": parts[", i, "] has shape ", parts[i].shape().str(), " but parts[0] has ", parts[0].shape().str(),
        "; N, H and W must match");
    channels += parts[i].dim(1);
  }
  Tensor out = Tensor::empty(parts[0].ctx(), {parts[0].dim(0), channels, parts[0].dim(2), parts[0].dim(3)});
  std::int64_t c0 = 0;
  for (auto& t : parts) {
    copy_channels(t, 0, {out}, c0, t.dim(1));
    c0 += t.dim(1);
  }
  return out;
}

}  // namespace kp::ops
