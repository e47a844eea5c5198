// Layers: parameters plus a forward. Built on engine/functional.h; a model composes them.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "engine/functional.h"
#include "engine/optim.h"

namespace kp::nn {

// Conv2d with Glorot-uniform kernels (TensorFlow's default initializer) and zero bias.
class Conv2d {
 public:
  Conv2d(Context& ctx, std::string name, std::int64_t cin, std::int64_t cout, int kernel, int dilation, bool bias,
         std::mt19937& rng);
  Var forward(Tape& tape, const Var& x) const;

  Var weight, bias;  // bias null when disabled
  int dilation;
};

// BatchNorm2d: beta (centre) always, gamma (scale) optional; running statistics start at 0 and 1.
class BatchNorm2d {
 public:
  BatchNorm2d(Context& ctx, std::string name, std::int64_t channels, bool scale, float momentum, float eps);
  Var forward(Tape& tape, const Var& x, bool training);
  // The batch norm and a leaky ReLU over x's tensor (fn::batch_norm_leaky_relu_inplace).
  Var forward_leaky_relu_inplace(Tape& tape, const Var& x, bool training, float slope);

  Var gamma, beta;  // gamma null without scale
  fn::BatchNormState state;
};

}  // namespace kp::nn
