#include "engine/ops/points.h"

namespace kp::ops {

namespace {
struct Push {
  std::uint64_t m, x, g, o;
  std::uint32_t batch, views, points, accumulate;
};

void check(const char* op, const Tensor& m, const Tensor& x) {
  common_context(op, {{"m", &m}, {"x", &x}});
  require_rank(op, "m", m, 4);
  require_rank(op, "x", x, 3);
  KP_REQUIRE(m.dim(2) == 4 && m.dim(3) == 4 && x.dim(2) == 3 && m.dim(0) == x.dim(0), op, ": m ", m.shape().str(),
             " and x ", x.shape().str(), " must be [B, V, 4, 4] and [B, K, 3]");
}
}  // namespace

Tensor project_points(const Tensor& m, const Tensor& x) {
  const char* op = "project_points";
  check(op, m, x);
  Context& ctx = m.ctx();
  Tensor out = Tensor::empty(ctx, {m.dim(0), m.dim(1), x.dim(1), 2});
  Push p{addr(m), addr(x), 0, addr(out), u32(op, m.dim(0)), u32(op, m.dim(1)), u32(op, x.dim(1)), 0};
  Accesses acc;
  acc.read(m).read(x).write(out);
  launch_1d(ctx, "project_points", {0}, p, out.numel() / 2, acc, op);
  return out;
}

void project_points_backward(const Tensor& m, const Tensor& x, const Tensor& g, const Out& dx) {
  const char* op = "project_points_backward";
  check(op, m, x);
  common_context(op, {{"m", &m}, {"g", &g}, {"dx", &dx.t}});
  require_shape(op, "g", g, {m.dim(0), m.dim(1), x.dim(1), 2});
  require_shape(op, "dx", dx.t, x.shape());
  KP_REQUIRE(m.dim(1) <= kMaxLoopTrips, op, ": ", m.dim(1), " maps per point exceed the kernel's loop limit");
  Push p{addr(m), addr(x), addr(g), addr(dx.t), u32(op, m.dim(0)), u32(op, m.dim(1)), u32(op, x.dim(1)), dx.accumulate};
  Accesses acc;
  acc.read(m).read(x).read(g).write(dx.t);
  if (dx.accumulate) acc.read(dx.t);
  launch_1d(m.ctx(), "project_points", {1}, p, x.dim(0) * x.dim(1), acc, op);
}

}  // namespace kp::ops
