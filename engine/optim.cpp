#include "engine/optim.h"

#include <cmath>

#include "engine/ops/pointwise.h"
#include "engine/ops/reduce.h"

namespace kp {

namespace {

struct AdamPush {
  std::uint64_t table, blocks, norms;
  std::uint32_t tensors, block_count;
  float lr_t, beta1, beta2, eps, clip;
};

// One row of shaders/adam_multi.comp's table (std430: four 8-byte addresses, then four 32-bit fields).
struct AdamEntry {
  std::uint64_t w, g, m, v;
  std::uint32_t n, first_block;
  float wd;
  std::uint32_t pad;
};
static_assert(sizeof(AdamEntry) == 48);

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
  // The parameters that got a gradient, in one table; rebuilt only when that set or a gradient's
  // storage changes (the gradients are kept from step to step, so normally once).
  std::vector<std::uint64_t> key;
  for (std::size_t i = 0; i < params_.size(); ++i)
    if (params_[i].var->has_grad) key.insert(key.end(), {i, ops::addr(params_[i].var->grad)});
  if (key.empty()) return;
  Context& ctx = params_.front().var->value.ctx();
  if (key != table_key_) {
    std::vector<AdamEntry> rows;
    std::vector<std::int32_t> blocks;
    for (std::size_t k = 0; k < key.size(); k += 2) {
      const std::size_t i = key[k];
      const Tensor& w = params_[i].var->value;
      KP_REQUIRE(w.numel() / ops::kLocal < ops::kMaxLoopTrips, "Adam: parameter '", params_[i].var->name, "' has ",
                 w.numel(), " elements; at most ", ops::kMaxLoopTrips * ops::kLocal, " per tensor");
      rows.push_back({ops::addr(w), ops::addr(params_[i].var->grad), ops::addr(m_[i]), ops::addr(v_[i]),
                      ops::u32("Adam", w.numel()), static_cast<std::uint32_t>(blocks.size()), params_[i].weight_decay,
                      0});
      blocks.insert(blocks.end(), ops::ceil_div(static_cast<std::uint64_t>(w.numel()), ops::kLocal),
                    static_cast<std::int32_t>(rows.size() - 1));
    }
    const auto* words = reinterpret_cast<const std::int32_t*>(rows.data());
    table_ = Tensor::from_ints(ctx, {static_cast<std::int64_t>(rows.size() * sizeof(AdamEntry) / 4)},
                               std::span<const std::int32_t>(words, rows.size() * sizeof(AdamEntry) / 4));
    blocks_ = Tensor::from_ints(ctx, {static_cast<std::int64_t>(blocks.size())}, blocks);
    norms_ = Tensor::empty(ctx, {static_cast<std::int64_t>(rows.size())});
    table_key_ = key;
  }
  const auto tensors = static_cast<std::uint32_t>(key.size() / 2);
  const auto block_count = static_cast<std::uint32_t>(blocks_.numel());
  const AdamPush push{ops::addr(table_), ops::addr(blocks_), ops::addr(norms_), tensors,       block_count, lr_t,
                      opt_.beta1,        opt_.beta2,         opt_.eps,          opt_.clip_norm};
  ops::Accesses acc;
  acc.read(table_).read(blocks_);
  for (std::size_t k = 0; k < key.size(); k += 2) {
    const std::size_t i = key[k];
    acc.read(params_[i].var->grad).read(params_[i].var->value).read(m_[i]).read(v_[i]);
  }
  if (opt_.clip_norm > 0)
    ops::launch(ctx, ctx.kernel("adam_multi", {ops::kLocal, 1, 1}, {0}), push, ctx.grid(tensors),
                ops::Accesses(acc).write(norms_), "adam_norms");
  acc.read(norms_);
  for (std::size_t k = 0; k < key.size(); k += 2) {
    const std::size_t i = key[k];
    acc.write(params_[i].var->value).write(m_[i]).write(v_[i]);
  }
  ops::launch(ctx, ctx.kernel("adam_multi", {ops::kLocal, 1, 1}, {1}), push, ctx.grid(block_count), acc, "adam");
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
