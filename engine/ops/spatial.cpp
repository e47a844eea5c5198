#include "engine/ops/spatial.h"

#include "engine/ops/reduce.h"

namespace kp::ops {

namespace {

struct SoftmaxPush {
  std::uint64_t x, dy, o;
  std::uint32_t rows, len, accumulate;
};

struct IntegralPush {
  std::uint64_t prob, g, o;
  std::uint32_t rows, width, len, accumulate;
};

std::int64_t plane(const Tensor& t) { return t.dim(2) * t.dim(3); }

}  // namespace

Tensor spatial_softmax(const Tensor& x) {
  const char* op = "spatial_softmax";
  require_rank(op, "x", x, 4);
  KP_REQUIRE(plane(x) > 0, op, ": x has an empty image, shape ", x.shape().str());
  Context& ctx = x.ctx();
  Tensor y = Tensor::empty(ctx, x.shape());
  const std::int64_t rows = x.dim(0) * x.dim(1);
  SoftmaxPush p{addr(x), 0, addr(y), u32(op, rows), u32(op, plane(x)), 0};
  Accesses acc;
  acc.read(x).write(y);
  launch(ctx, ctx.kernel("softmax", {row_local_size(op, ctx, plane(x), 3), 1, 1}, {0}), p, ctx.grid(rows), acc, op);
  return y;
}

void spatial_softmax_backward(const Tensor& y, const Tensor& dy, const Out& dx) {
  const char* op = "spatial_softmax_backward";
  Context& ctx = common_context(op, {{"y", &y}, {"dy", &dy}, {"dx", &dx.t}});
  require_rank(op, "y", y, 4);
  require_shape(op, "dy", dy, y.shape());
  require_shape(op, "dx", dx.t, y.shape());
  const std::int64_t rows = y.dim(0) * y.dim(1);
  SoftmaxPush p{addr(y), addr(dy), addr(dx.t), u32(op, rows), u32(op, plane(y)), dx.accumulate};
  Accesses acc;
  acc.read(y).read(dy).write(dx.t);
  if (dx.accumulate) acc.read(dx.t);
  launch(ctx, ctx.kernel("softmax", {row_local_size(op, ctx, plane(y), 2), 1, 1}, {1}), p, ctx.grid(rows), acc, op);
}

Tensor expect_grid(const Tensor& prob) {
  const char* op = "expect_grid";
  require_rank(op, "prob", prob, 4);
  Context& ctx = prob.ctx();
  Tensor uv = Tensor::empty(ctx, {prob.dim(0), prob.dim(1), 2});
  const std::int64_t rows = prob.dim(0) * prob.dim(1);
  IntegralPush p{addr(prob), 0, addr(uv), u32(op, rows), u32(op, prob.dim(3)), u32(op, plane(prob)), 0};
  Accesses acc;
  acc.read(prob).write(uv);
  launch(ctx, ctx.kernel("integral", {row_local_size(op, ctx, plane(prob), 1), 1, 1}, {0}), p, ctx.grid(rows), acc, op);
  return uv;
}

void expect_grid_backward(const Tensor& duv, const Out& dprob) {
  const char* op = "expect_grid_backward";
  Context& ctx = common_context(op, {{"duv", &duv}, {"dprob", &dprob.t}});
  require_rank(op, "dprob", dprob.t, 4);
  require_shape(op, "duv", duv, {dprob.t.dim(0), dprob.t.dim(1), 2});
  const std::int64_t rows = dprob.t.dim(0) * dprob.t.dim(1);
  IntegralPush p{
      0, addr(duv), addr(dprob.t), u32(op, rows), u32(op, dprob.t.dim(3)), u32(op, plane(dprob.t)), dprob.accumulate};
  Accesses acc;
  acc.read(duv).write(dprob.t);
  if (dprob.accumulate) acc.read(dprob.t);
  launch_1d(ctx, "integral", {1}, p, dprob.t.numel(), acc, op);
}

Tensor expect_map(const Tensor& prob, const Tensor& m) {
  const char* op = "expect_map";
  common_context(op, {{"prob", &prob}, {"m", &m}});
  require_rank(op, "prob", prob, 4);
  require_shape(op, "m", m, prob.shape());
  Tensor e = Tensor::empty(prob.ctx(), {prob.dim(0), prob.dim(1)});
  reduce_rows(RowReduce::dot, prob, m, {}, std::max<std::int64_t>(plane(prob), 1), 1, 1.0f, {e});
  return e;
}

void expect_map_backward(const Tensor& prob, const Tensor& m, const Tensor& de, const Out& dprob, const Out& dm) {
  const char* op = "expect_map_backward";
  common_context(op, {{"prob", &prob}, {"m", &m}, {"de", &de}, {"dprob", &dprob.t}, {"dm", &dm.t}});
  require_rank(op, "prob", prob, 4);
  require_shape(op, "m", m, prob.shape());
  require_shape(op, "de", de, {prob.dim(0), prob.dim(1)});
  if (dprob.t.defined()) {
    require_shape(op, "dprob", dprob.t, prob.shape());
    broadcast_rows(de, m, plane(prob), 1.0f, dprob);
  }
  if (dm.t.defined()) {
    require_shape(op, "dm", dm.t, prob.shape());
    broadcast_rows(de, prob, plane(prob), 1.0f, dm);
  }
}

}  // namespace kp::ops
