// Optimizers as device kernels (shaders/adam_multi.comp, sgd.comp). Per tensor: the L2 weight-decay
// gradient 2*wd*w is added (the loss term wd * sum w^2, as the reference adds it), the gradient
// is clipped by its norm (computed on the device, no host round trip), then the update runs.
// Adam does this for all tensors in two dispatches and leaves the gradients as they are; Sgd per
// tensor. Tensors that got no gradient in the last backward pass are left alone.
#pragma once

#include <cstdint>
#include <vector>

#include "engine/autograd.h"

namespace kp {

struct Parameter {
  Var var;
  float weight_decay = 0;  // wd in loss += wd * sum(w^2)
};

struct AdamOptions {
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float eps = 1e-8f;
  float clip_norm = 0;  // per-tensor gradient norm limit; 0: no clipping
};

class Adam {
 public:
  Adam(std::vector<Parameter> params, AdamOptions options = {});
  // Records one update with learning rate lr (bias-corrected as TensorFlow's Adam does).
  void step(float lr);

  std::int64_t steps() const { return steps_; }
  void set_steps(std::int64_t t) { steps_ = t; }
  const std::vector<Parameter>& params() const { return params_; }
  // Moment estimates, one per parameter (for checkpoints).
  const std::vector<Tensor>& first_moments() const { return m_; }
  const std::vector<Tensor>& second_moments() const { return v_; }

 private:
  std::vector<Parameter> params_;
  AdamOptions opt_;
  std::vector<Tensor> m_, v_;
  std::int64_t steps_ = 0;
  // shaders/adam_multi.comp's tensor table, block map and norms, for the parameters in table_key_.
  Tensor table_, blocks_, norms_;
  std::vector<std::uint64_t> table_key_;  // (index, gradient address) per parameter with a gradient
};

struct SgdOptions {
  float momentum = 0;
  float clip_norm = 0;
};

class Sgd {
 public:
  Sgd(std::vector<Parameter> params, SgdOptions options = {});
  void step(float lr);
  std::vector<Tensor>& momentum_buffers() { return buf_; }

 private:
  std::vector<Parameter> params_;
  SgdOptions opt_;
  std::vector<Tensor> buf_;
};

}  // namespace kp
