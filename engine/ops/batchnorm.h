// Batch normalization over N, H, W per channel of an NCHW tensor (shaders/batchnorm*.comp).
// Training uses batch statistics (biased variance to normalize) and moves the running statistics
// by running = momentum*running + (1-momentum)*batch (unbiased variance); inference uses the
// running statistics. gamma (scale) is optional; beta (centre) is always there.
#pragma once

#include <optional>

#include "engine/ops/launch.h"

namespace kp {
class Collective;
}

namespace kp::ops {

struct BatchNormSaved {
  Tensor mean;    // [C] the statistics the forward normalized with
  Tensor invstd;  // [C] 1/sqrt(var + eps)
};

struct BatchNormArgs {
  Tensor gamma;                      // [C] or undefined (no scale)
  Tensor beta;                       // [C]
  Tensor running_mean, running_var;  // [C]
  float momentum = 0.999f;
  float eps = 1e-8f;
  // Synchronized batch norm (data-parallel training): training statistics over the batches of all
  // ranks of the group, so N ranks at batch b compute what one process computes at N x b. Each
  // use is a host round trip (forward twice, backward once per layer). Null: this rank's batch.
  Collective* sync = nullptr;
};

// Training forward; updates the running statistics when update_running. With leaky_slope, y is
// the leaky ReLU of the batch norm output (one pass). y may be x itself (in place).
BatchNormSaved batch_norm_train(const Tensor& x, const BatchNormArgs& args, const Tensor& y, bool update_running = true,
                                std::optional<float> leaky_slope = std::nullopt);
// Inference forward with the running statistics.
BatchNormSaved batch_norm_eval(const Tensor& x, const BatchNormArgs& args, const Tensor& y,
                               std::optional<float> leaky_slope = std::nullopt);
// The forward's input recovered from its output y (x = mean + (y - beta) / (gamma*invstd), through
// the leaky ReLU's inverse with leaky_slope > 0), so that training keeps one tensor per layer.
// Exact up to rounding while gamma is not 0 (a channel with gamma 0 comes back as its mean).
Tensor batch_norm_input_from_output(const Tensor& y, const BatchNormArgs& args, const BatchNormSaved& saved,
                                    std::optional<float> leaky_slope = std::nullopt);

// Backward of either mode (training: through the batch statistics). Any of dx, dgamma, dbeta may
// be undefined to skip it.
void batch_norm_backward(const Tensor& x, const Tensor& dy, const BatchNormArgs& args, const BatchNormSaved& saved,
                         bool training, const Out& dx, const Out& dgamma, const Out& dbeta);

// The backward of y = leaky_relu(batch_norm(x), slope) from y and dy alone (y may be the forward's
// in-place output; x is not needed): what batch_norm_input_from_output, leaky_relu_backward and
// batch_norm_backward compute together, in two passes over memory instead of six.
void batch_norm_leaky_relu_backward(const Tensor& y, const Tensor& dy, const BatchNormArgs& args,
                                    const BatchNormSaved& saved, bool training, float slope, const Out& dx,
                                    const Out& dgamma, const Out& dbeta);

// The inference-mode batch norm as one per-channel affine map, to fold into the preceding
// convolution: scale = gamma / sqrt(running_var + eps), shift = beta - running_mean * scale.
struct FoldedBatchNorm {
  Tensor scale, shift;  // [C]
};
FoldedBatchNorm batch_norm_fold(const BatchNormArgs& args);

// Per-channel affine map of [N, C, H, W]: y = x * scale[c] + shift[c] (batch norm's inference
// form with mean 0), and its backward to x: dx (+)= dy * scale[c].
Tensor channel_affine(const Tensor& x, const Tensor& scale, const Tensor& shift);
void channel_affine_backward(const Tensor& dy, const Tensor& scale, const Out& dx);

}  // namespace kp::ops
