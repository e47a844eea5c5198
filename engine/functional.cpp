#include "engine/functional.h"

#include "core/error.h"

#include "engine/ops/batchnorm.h"
#include "engine/ops/concat.h"
#include "engine/ops/conv2d.h"
#include "engine/ops/gather.h"
#include "engine/ops/points.h"
#include "engine/ops/pointwise.h"
#include "engine/ops/reduce.h"
#include "engine/ops/spatial.h"
#include "engine/ops/window.h"

namespace kp::fn {

namespace {
bool wants(const Var& v) { return v && v->requires_grad; }

// The backward of a batch norm whose input values were `input` (with slope: of leaky(bn(x)) whose
// output was `input`), for whichever of x, gamma, beta want a gradient.
void batch_norm_grads(const Tensor& input, const Tensor& dy, const Var& x, const Var& gamma, const Var& beta,
                      const ops::BatchNormArgs& args, const ops::BatchNormSaved& saved, bool training,
                      std::optional<float> slope = std::nullopt) {
  ops::Out dx = wants(x) ? Tape::grad_of(x) : ops::Out{};
  ops::Out dgamma = wants(gamma) ? Tape::grad_of(gamma) : ops::Out{};
  ops::Out dbeta = wants(beta) ? Tape::grad_of(beta) : ops::Out{};
  // dgamma comes out of the same kernel as dbeta: give it a scratch dbeta if beta is frozen.
  if (dgamma.t.defined() && !dbeta.t.defined()) dbeta.t = Tensor::empty(beta->value.ctx(), beta->value.shape());
  if (slope)
    ops::batch_norm_leaky_relu_backward(input, dy, args, saved, training, *slope, dx, dgamma, dbeta);
  else
    ops::batch_norm_backward(input, dy, args, saved, training, dx, dgamma, dbeta);
}
}  // namespace

Var conv2d(Tape& tape, const Var& x, const Var& w, const Var& bias, int dilation) {
  Var y = make_var(ops::conv2d(x->value, w->value, bias ? bias->value : Tensor(), dilation));
  if (needs_grad(tape, {&x, &w, &bias})) {
    std::vector<Var> inputs{x, w};
    if (bias) inputs.push_back(bias);
    tape.record("conv2d", inputs, y, [x, w, bias, y, dilation] {
      if (wants(x)) ops::conv2d_backward_data(y->grad, w->value, dilation, Tape::grad_of(x));
      if (wants(w)) ops::conv2d_backward_weight(x->value, y->grad, dilation, Tape::grad_of(w));
      if (wants(bias)) ops::conv2d_backward_bias(y->grad, Tape::grad_of(bias));
    });
  }
  return y;
}

ops::BatchNormArgs batch_norm_args(const Var& gamma, const Var& beta, const BatchNormState& state) {
  return {gamma ? gamma->value : Tensor(),
          beta->value,
          state.running_mean,
          state.running_var,
          state.momentum,
          state.eps,
          state.sync};
}

Var batch_norm(Tape& tape, const Var& x, const Var& gamma, const Var& beta, BatchNormState& state, bool training) {
  const ops::BatchNormArgs args = batch_norm_args(gamma, beta, state);
  Var y = make_var(Tensor::empty(x->value.ctx(), x->value.shape()));
  ops::BatchNormSaved saved =
      training ? ops::batch_norm_train(x->value, args, y->value) : ops::batch_norm_eval(x->value, args, y->value);
  if (needs_grad(tape, {&x, &gamma, &beta})) {
    std::vector<Var> inputs{x, beta};
    if (gamma) inputs.push_back(gamma);
    tape.record("batch_norm", inputs, y, [x, gamma, beta, y, args, saved, training] {
      batch_norm_grads(x->value, y->grad, x, gamma, beta, args, saved, training);
    });
  }
  return y;
}

Var batch_norm_leaky_relu_inplace(Tape& tape, const Var& x, const Var& gamma, const Var& beta, BatchNormState& state,
                                  bool training, float slope) {
  const ops::BatchNormArgs args = batch_norm_args(gamma, beta, state);
  ops::BatchNormSaved saved = training ? ops::batch_norm_train(x->value, args, x->value, true, slope)
                                       : ops::batch_norm_eval(x->value, args, x->value, slope);
  Var y = make_var(x->value);
  if (needs_grad(tape, {&x, &gamma, &beta})) {
    std::vector<Var> inputs{x, beta};
    if (gamma) inputs.push_back(gamma);
    tape.record("batch_norm_leaky_relu_inplace", inputs, y, [x, gamma, beta, y, args, saved, training, slope] {
      batch_norm_grads(y->value, y->grad, x, gamma, beta, args, saved, training, slope);
    });
  }
  return y;
}

Var leaky_relu(Tape& tape, const Var& x, float slope) {
  Var y = make_var(ops::leaky_relu(x->value, slope));
  if (needs_grad(tape, {&x}))
    tape.record("leaky_relu", {x}, y,
                [x, y, slope] { ops::leaky_relu_backward(x->value, y->grad, slope, Tape::grad_of(x)); });
  return y;
}

Var concat_channels(Tape& tape, const std::vector<Var>& parts) {
  std::vector<Tensor> values;
  bool any = false;
  for (auto& p : parts) {
    values.push_back(p->value);
    any = any || wants(p);
  }
  Var y = make_var(ops::concat_channels(values));
  if (tape.enabled() && any)
    tape.record("concat_channels", parts, y, [parts, y] {
      std::int64_t c0 = 0;
      for (auto& p : parts) {
        const std::int64_t c = p->value.dim(1);
        if (wants(p)) ops::copy_channels(y->grad, c0, Tape::grad_of(p), 0, c);
        c0 += c;
      }
    });
  return y;
}

Var spatial_softmax(Tape& tape, const Var& x) {
  Var y = make_var(ops::spatial_softmax(x->value));
  if (needs_grad(tape, {&x}))
    tape.record("spatial_softmax", {x}, y,
                [x, y] { ops::spatial_softmax_backward(y->value, y->grad, Tape::grad_of(x)); });
  return y;
}

Var expect_grid(Tape& tape, const Var& prob) {
  Var y = make_var(ops::expect_grid(prob->value));
  if (needs_grad(tape, {&prob}))
    tape.record("expect_grid", {prob}, y, [prob, y] { ops::expect_grid_backward(y->grad, Tape::grad_of(prob)); });
  return y;
}

Var expect_map(Tape& tape, const Var& prob, const Var& m) {
  Var y = make_var(ops::expect_map(prob->value, m->value));
  if (needs_grad(tape, {&prob, &m}))
    tape.record("expect_map", {prob, m}, y, [prob, m, y] {
      ops::expect_map_backward(prob->value, m->value, y->grad, wants(prob) ? Tape::grad_of(prob) : ops::Out{},
                               wants(m) ? Tape::grad_of(m) : ops::Out{});
    });
  return y;
}

Var spatial_mean(Tape& tape, const Var& x) {
  Var y = make_var(ops::spatial_mean(x->value));
  if (needs_grad(tape, {&x}))
    tape.record("spatial_mean", {x}, y, [x, y] { ops::spatial_mean_backward(y->grad, Tape::grad_of(x)); });
  return y;
}

Var project_points(Tape& tape, const Tensor& m, const Var& x) {
  Var y = make_var(ops::project_points(m, x->value));
  if (needs_grad(tape, {&x}))
    tape.record("project_points", {x}, y,
                [m, x, y] { ops::project_points_backward(m, x->value, y->grad, Tape::grad_of(x)); });
  return y;
}

Var gather_pixels(Tape& tape, const Var& x, const Tensor& idx) {
  Var y = make_var(ops::gather_pixels(x->value, idx));
  if (needs_grad(tape, {&x}))
    tape.record("gather_pixels", {x}, y, [idx, x, y] { ops::gather_pixels_backward(idx, y->grad, Tape::grad_of(x)); });
  return y;
}

Var row_min(Tape& tape, const Var& x) {
  auto m = std::make_shared<ops::RowMin>(ops::row_min(x->value));
  Var y = make_var(m->value);
  if (needs_grad(tape, {&x}))
    tape.record("row_min", {x}, y, [m, x, y] { ops::row_min_backward(*m, y->grad, Tape::grad_of(x)); });
  return y;
}

Var row_sum(Tape& tape, const Var& x, std::int64_t len) {
  KP_REQUIRE(len > 0 && x->value.numel() % len == 0, "row_sum: ", x->value.numel(),
             " elements do not split into rows of ", len);
  Var y = make_var(Tensor::empty(x->value.ctx(), {x->value.numel() / len}));
  ops::reduce_rows(ops::RowReduce::sum, x->value, {}, {}, len, 1, 1.0f, {y->value});
  if (needs_grad(tape, {&x}))
    tape.record("row_sum", {x}, y, [x, y, len] { ops::broadcast_rows(y->grad, {}, len, 1.0f, Tape::grad_of(x)); });
  return y;
}

Var channel_affine(Tape& tape, const Var& x, const std::vector<float>& scale, const std::vector<float>& shift) {
  Context& ctx = x->value.ctx();
  const std::int64_t c = static_cast<std::int64_t>(scale.size());
  const Tensor s = Tensor::from(ctx, {c}, scale), b = Tensor::from(ctx, {c}, shift);
  Var y = make_var(ops::channel_affine(x->value, s, b));
  if (needs_grad(tape, {&x}))
    tape.record("channel_affine", {x}, y, [x, y, s] { ops::channel_affine_backward(y->grad, s, Tape::grad_of(x)); });
  return y;
}

Var slice_channels(Tape& tape, const Var& x, std::int64_t c0, std::int64_t count) {
  ops::require_rank("slice_channels", "x", x->value, 4);
  const Shape& s = x->value.shape();
  Var y = make_var(Tensor::empty(x->value.ctx(), {s[0], count, s[2], s[3]}));
  ops::copy_channels(x->value, c0, {y->value}, 0, count);
  if (needs_grad(tape, {&x}))
    tape.record("slice_channels", {x}, y, [x, y, c0, count] {
      ops::Out dx = Tape::grad_of(x);
      if (!dx.accumulate) dx.t.fill(0.0f);  // the channels outside the slice get no gradient
      ops::copy_channels(y->grad, 0, {dx.t, true}, c0, count);
    });
  return y;
}

Var crop_spatial(Tape& tape, const Var& x, const ops::Window& window) {
  Var y = make_var(ops::crop_spatial(x->value, window));
  if (needs_grad(tape, {&x}))
    tape.record("crop_spatial", {x}, y, [x, y, window] {
      ops::Out dx = Tape::grad_of(x);
      if (!dx.accumulate) dx.t.fill(0.0f);  // the pixels outside the window get no gradient
      ops::copy_window(y->grad, {0, 0, window.h, window.w}, {dx.t, true}, window.top, window.left);
    });
  return y;
}

Var tile(Tape& tape, const Var& x, std::int64_t copies) {
  ops::require_rank("tile", "x", x->value, 2);
  const std::int64_t a = x->value.dim(0), b = x->value.dim(1);
  if (b == 1) {  // each value repeated: one broadcast, and its backward one row sum (not a copy per copy)
    Var y = make_var(Tensor::empty(x->value.ctx(), {a, copies, 1}));
    ops::broadcast_rows(x->value, Tensor(), copies, 1.0f, {y->value});
    if (needs_grad(tape, {&x}))
      tape.record("tile", {x}, y, [x, y, copies] {
        ops::reduce_rows(ops::RowReduce::sum, y->grad, Tensor(), Tensor(), copies, 1, 1.0f, Tape::grad_of(x));
      });
    return y;
  }
  const Tensor src = x->value.reshape({a, 1, b, 1});
  Var y = make_var(Tensor::empty(x->value.ctx(), {a, copies, b}));
  const Tensor dst = y->value.reshape({a, copies, b, 1});
  for (std::int64_t p = 0; p < copies; ++p) ops::copy_channels(src, 0, {dst}, p, 1);
  if (needs_grad(tape, {&x}))
    tape.record("tile", {x}, y, [x, y, a, b, copies] {
      ops::Out dx = Tape::grad_of(x);
      const Tensor d = dx.t.reshape({a, 1, b, 1}), g = y->grad.reshape({a, copies, b, 1});
      for (std::int64_t p = 0; p < copies; ++p) ops::copy_channels(g, p, {d, dx.accumulate || p > 0}, 0, 1);
    });
  return y;
}

Var reshape(Tape& tape, const Var& x, const Shape& shape) {
  Var y = make_var(x->value.reshape(shape));
  if (needs_grad(tape, {&x}))
    tape.record("reshape", {x}, y, [x, y] {
      ops::Out dx = Tape::grad_of(x);
      ops::axpby(y->grad.reshape(x->value.shape()), 1.0f, {}, 0.0f, dx);
    });
  return y;
}

namespace {
// a + beta*b, the body of add and sub.
Var add_scaled(Tape& tape, const char* op, const Var& a, const Var& b, float beta) {
  Var y = make_var(Tensor::empty(a->value.ctx(), a->value.shape()));
  ops::axpby(a->value, 1.0f, b->value, beta, {y->value});
  if (needs_grad(tape, {&a, &b}))
    tape.record(op, {a, b}, y, [a, b, y, beta] {
      if (wants(a)) ops::axpby(y->grad, 1.0f, {}, 0.0f, Tape::grad_of(a));
      if (wants(b)) ops::axpby(y->grad, beta, {}, 0.0f, Tape::grad_of(b));
    });
  return y;
}
}  // namespace

Var add(Tape& tape, const Var& a, const Var& b) { return add_scaled(tape, "add", a, b, 1.0f); }
Var sub(Tape& tape, const Var& a, const Var& b) { return add_scaled(tape, "sub", a, b, -1.0f); }

Var mul(Tape& tape, const Var& a, const Var& b) {
  Var y = make_var(ops::mul(a->value, b->value));
  if (needs_grad(tape, {&a, &b}))
    tape.record("mul", {a, b}, y, [a, b, y] {
      if (wants(a)) ops::mul_into(y->grad, b->value, 1.0f, Tape::grad_of(a));
      if (wants(b)) ops::mul_into(y->grad, a->value, 1.0f, Tape::grad_of(b));
    });
  return y;
}

Var scale(Tape& tape, const Var& a, float alpha) {
  Var y = make_var(ops::scale(a->value, alpha));
  if (needs_grad(tape, {&a}))
    tape.record("scale", {a}, y, [a, y, alpha] { ops::axpby(y->grad, alpha, {}, 0.0f, Tape::grad_of(a)); });
  return y;
}

Var sum(Tape& tape, const Var& x) {
  Var y = make_var(ops::sum(x->value));
  if (needs_grad(tape, {&x}))
    tape.record("sum", {x}, y, [x, y] {
      ops::broadcast_rows(y->grad, {}, std::max<std::int64_t>(x->value.numel(), 1), 1.0f, Tape::grad_of(x));
    });
  return y;
}

Var sum_squares(Tape& tape, const Var& x) {
  Var y = make_var(ops::sum_squares(x->value));
  if (needs_grad(tape, {&x}))
    tape.record("sum_squares", {x}, y, [x, y] {
      ops::broadcast_rows(y->grad, x->value, std::max<std::int64_t>(x->value.numel(), 1), 2.0f, Tape::grad_of(x));
    });
  return y;
}

}  // namespace kp::fn
