#include "engine/optim.h"

#include <cmath>

#include "engine/ops/pointwise.h"
#include "engine/ops/reduce.h"

namespace kp {

namespace {

struct AdamPush {
  std::uint64_t w, g, m, v, norm_sq;
  std::uint32_t n;
  float lr_t, beta1, beta2, eps, clip;
};

struct SgdPush {
  std::uint64_t w, g, buf, norm_sq;
  std::uint32_t n;
  float lr, momentum, clip;
};

void check_params(const char* op, const std::vector<Parameter>& params) {
  for (std::size_t i = 0; i < params.size(); ++i) {
    const auto& p = params[i];
    KP_REQUIRE(p.var && p.var->value.defined(), op, ": parameter ", i, " is undefined");
    ops::require_f32(op, p.var->name.empty() ? "parameter" : p.var->name, p.var->value);
    KP_REQUIRE(p.var->requires_grad, op, ": parameter '", p.var->name, "' does not require a gradient");
    KP_REQUIRE(p.weight_decay >= 0, op, ": negative weight decay ", p.weight_decay, " for '", p.var->name, "'");
  }
}

// Adds the weight-decay gradient and returns ||g||^2 on the device when clipping (else undefined).
Tensor prepare_gradient(const Parameter& p, float clip) {
  const Tensor& w = p.var->value;
  const Tensor& g = p.var->grad;
  if (p.weight_decay > 0) ops::axpby(g, 1.0f, w, 2.0f * p.weight_decay, {g});
  return clip > 0 ? ops::sum_squares(g) : Tensor();
}

}  // namespace

Adam::Adam(std::vector<Parameter> params, AdamOptions options) : params_(std::move(params)), opt_(options) {
  check_params("Adam", params_);
  KP_REQUIRE(
      opt_.beta1 >= 0 && opt_.beta1 < 1 && opt_.beta2 >= 0 && opt_.beta2 < 1 && opt_.eps >= 0 && opt_.clip_norm >= 0,
      "Adam: beta1 ", opt_.beta1, ", beta2 ", opt_.beta2, " must be in [0, 1), eps ", opt_.eps, " and clip_norm ",
      opt_.clip_norm, " non-negative");
  for (auto& p : params_) {
    m_.push_back(Tensor::zeros(p.var->value.ctx(), p.var->value.shape()));
    v_.push_back(Tensor::zeros(p.var->value.ctx(), p.var->value.shape()));
  }
}

void Adam::step(float lr) {
  ++steps_;
  const double t = static_cast<double>(steps_);
  const float lr_t =
      static_cast<float>(lr * std::sqrt(1.0 - std::pow(opt_.beta2, t)) / (1.0 - std::pow(opt_.beta1, t)));
  for (std::size_t i = 0; i < params_.size(); ++i) {
    const auto& p = params_[i];
    if (!p.var->has_grad) continue;
    Tensor norm_sq = prepare_gradient(p, opt_.clip_norm);
    const Tensor& w = p.var->value;
    AdamPush push{ops::addr(w),
                  ops::addr(p.var->grad),
                  ops::addr(m_[i]),
                  ops::addr(v_[i]),
                  ops::addr(norm_sq),
                  ops::u32("Adam", w.numel()),
                  lr_t,
                  opt_.beta1,
                  opt_.beta2,
                  opt_.eps,
                  opt_.clip_norm};
    ops::Accesses acc;
    acc.read(p.var->grad).read(norm_sq).read(w).write(w).read(m_[i]).write(m_[i]).read(v_[i]).write(v_[i]);
    ops::launch_1d(w.ctx(), "adam", {}, push, w.numel(), acc, "adam");
  }
}

Sgd::Sgd(std::vector<Parameter> params, SgdOptions options) : params_(std::move(params)), opt_(options) {
  check_params("Sgd", params_);
  KP_REQUIRE(opt_.momentum >= 0 && opt_.momentum < 1 && opt_.clip_norm >= 0, "Sgd: momentum ", opt_.momentum,
             " must be in [0, 1) and clip_norm ", opt_.clip_norm, " non-negative");
  for (auto& p : params_)
    buf_.push_back(opt_.momentum > 0 ? Tensor::zeros(p.var->value.ctx(), p.var->value.shape()) : Tensor());
}

void Sgd::step(float lr) {
  for (std::size_t i = 0; i < params_.size(); ++i) {
    const auto& p = params_[i];
    if (!p.var->has_grad) continue;
    Tensor norm_sq = prepare_gradient(p, opt_.clip_norm);
    const Tensor& w = p.var->value;
    SgdPush push{
        ops::addr(w), ops::addr(p.var->grad), ops::addr(buf_[i]), ops::addr(norm_sq), ops::u32("Sgd", w.numel()),
        lr,           opt_.momentum,          opt_.clip_norm};
    ops::Accesses acc;
    acc.read(p.var->grad).read(norm_sq).read(w).write(w).read(buf_[i]).write(buf_[i]);
    ops::launch_1d(w.ctx(), "sgd", {}, push, w.numel(), acc, "sgd");
  }
}

}  // namespace kp
