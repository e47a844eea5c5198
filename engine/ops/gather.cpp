#include "engine/ops/gather.h"

namespace kp::ops {

namespace {
struct GatherPush {
  std::uint64_t x, y, dx, idx, link;
  std::uint32_t n, c, l, points, accumulate;
};

void check_indices(const char* op, const Tensor& idx, std::int64_t n) {
  require_defined(op, "idx", idx);
  KP_REQUIRE(idx.dtype() == DType::i32 && idx.shape().rank() == 2, op, ": idx must be int32 pixel indices [N, P], got ",
             dtype_name(idx.dtype()), " ", idx.shape().str());
  KP_REQUIRE(idx.dim(0) == n, op, ": idx has ", idx.dim(0), " rows for ", n, " samples");
  // The links pass walks a sample's points twice per invocation.
  KP_REQUIRE(idx.dim(1) >= 1 && 2 * idx.dim(1) <= kMaxLoopTrips, op, ": ", idx.dim(1), " points per sample (1 to ",
             kMaxLoopTrips / 2, ")");
}
}  // namespace

Tensor gather_pixels(const Tensor& x, const Tensor& idx) {
  const char* op = "gather_pixels";
  Context& ctx = common_context(op, {{"x", &x}, {"idx", &idx}});
  require_f32(op, "x", x);
  require_rank(op, "x", x, 4);
  check_indices(op, idx, x.dim(0));
  Tensor y = Tensor::empty(ctx, {x.dim(0), x.dim(1), 1, idx.dim(1)});
  GatherPush p{addr(x),
               addr(y),
               0,
               addr(idx),
               0,
               u32(op, x.dim(0)),
               u32(op, x.dim(1)),
               u32(op, x.dim(2) * x.dim(3)),
               u32(op, idx.dim(1)),
               0};
  Accesses acc;
  acc.read(x).read(idx).write(y);
  launch_1d(ctx, "gather", {0}, p, y.numel(), acc, op);
  return y;
}

void gather_pixels_backward(const Tensor& idx, const Tensor& dy, const Out& dx) {
  const char* op = "gather_pixels_backward";
  Context& ctx = common_context(op, {{"idx", &idx}, {"dy", &dy}, {"dx", &dx.t}});
  require_f32(op, "dx", dx.t);
  require_rank(op, "dx", dx.t, 4);
  check_indices(op, idx, dx.t.dim(0));
  require_shape(op, "dy", dy, {dx.t.dim(0), dx.t.dim(1), 1, idx.dim(1)});
  const std::int64_t n = dx.t.dim(0), points = idx.dim(1);
  Tensor link = Tensor::empty(ctx, {n, points, 2}, DType::i32);
  GatherPush p{0,
               addr(dy),
               addr(dx.t),
               addr(idx),
               addr(link),
               u32(op, n),
               u32(op, dx.t.dim(1)),
               u32(op, dx.t.dim(2) * dx.t.dim(3)),
               u32(op, points),
               1};
  // The links pass sees only what it declares (the race check refuses an address it does not).
  GatherPush lp = p;
  lp.y = lp.dx = 0;
  Accesses links;
  links.read(idx).write(link);
  launch_1d(ctx, "gather", {1}, lp, n * points, links, op);
  if (!dx.accumulate) dx.t.fill(0.0f);  // pixels that no point names
  Accesses acc;
  acc.read(idx).read(link).read(dy).read(dx.t).write(dx.t);
  launch_1d(ctx, "gather", {2}, p, dy.numel(), acc, op);
}

}  // namespace kp::ops
