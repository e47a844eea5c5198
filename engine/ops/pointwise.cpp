#include "engine/ops/pointwise.h"

namespace kp::ops {

namespace {

enum Op : std::int32_t { kAxpby = 0, kMul = 1, kLeaky = 2, kLeakyBwd = 3 };

struct Push {
  std::uint64_t a, b, o;
  std::uint32_t n;
  float alpha, beta;
  std::uint32_t accumulate;
};

void run(std::string_view op_name, Op op, const Tensor& a, const Tensor& b, float alpha, float beta, const Out& out) {
  Context& ctx = common_context(op_name, {{"a", &a}, {"b", &b}, {"out", &out.t}});
  require_f32(op_name, "a", a);
  require_f32(op_name, "out", out.t);
  KP_REQUIRE(a.shape() == out.t.shape(), op_name, ": a has shape ", a.shape().str(), " but out has shape ",
             out.t.shape().str());
  const bool uses_b = op != kLeaky && !(op == kAxpby && beta == 0.0f);
  if (uses_b) {
    require_f32(op_name, "b", b);
    KP_REQUIRE(a.shape() == b.shape(), op_name, ": a has shape ", a.shape().str(), " but b has shape ", b.shape().str(),
               "; elementwise ops need equal shapes");
  }
  Push p{addr(a), uses_b ? addr(b) : addr(a), addr(out.t), u32(op_name, a.numel()), alpha, beta, out.accumulate};
  Accesses acc;
  acc.read(a).write(out.t);
  if (uses_b) acc.read(b);
  if (out.accumulate) acc.read(out.t);
  launch_1d(ctx, "elementwise", {op}, p, a.numel(), acc, op_name);
}

Tensor like(const Tensor& a) { return Tensor::empty(a.ctx(), a.shape()); }

}  // namespace

void axpby(const Tensor& a, float alpha, const Tensor& b, float beta, const Out& out) {
  run("axpby", kAxpby, a, b, alpha, beta, out);
}
void mul_into(const Tensor& a, const Tensor& b, float alpha, const Out& out) { run("mul", kMul, a, b, alpha, 0, out); }

Tensor add(const Tensor& a, const Tensor& b) {
  require_f32("add", "a", a);
  Tensor o = like(a);
  run("add", kAxpby, a, b, 1, 1, {o});
  return o;
}
Tensor sub(const Tensor& a, const Tensor& b) {
  require_f32("sub", "a", a);
  Tensor o = like(a);
  run("sub", kAxpby, a, b, 1, -1, {o});
  return o;
}
Tensor mul(const Tensor& a, const Tensor& b) {
  require_f32("mul", "a", a);
  Tensor o = like(a);
  run("mul", kMul, a, b, 1, 0, {o});
  return o;
}
Tensor scale(const Tensor& a, float alpha) {
  require_f32("scale", "a", a);
  Tensor o = like(a);
  run("scale", kAxpby, a, Tensor(), alpha, 0, {o});
  return o;
}
Tensor leaky_relu(const Tensor& x, float slope) {
  require_f32("leaky_relu", "x", x);
  Tensor o = like(x);
  run("leaky_relu", kLeaky, x, Tensor(), slope, 0, {o});
  return o;
}
void leaky_relu_backward(const Tensor& x, const Tensor& dy, float slope, const Out& dx) {
  run("leaky_relu_backward", kLeakyBwd, x, dy, slope, 0, dx);
}

}  // namespace kp::ops
