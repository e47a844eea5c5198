#include "engine/layers.h"

#include <cmath>

#include "core/error.h"

namespace kp::nn {

Conv2d::Conv2d(Context& ctx, std::string name, std::int64_t cin, std::int64_t cout, int kernel, int dilation_,
               bool with_bias, std::mt19937& rng)
    : dilation(dilation_) {
  KP_REQUIRE(cin > 0 && cout > 0 && (kernel == 1 || kernel == 3) && dilation_ >= 1, "Conv2d '", name, "': cin ", cin,
             ", cout ", cout, ", kernel ", kernel, ", dilation ", dilation_,
             " (need positive channels, kernel 1 or 3)");
  const double fan_in = static_cast<double>(cin) * kernel * kernel,
               fan_out = static_cast<double>(cout) * kernel * kernel;
  const float limit = static_cast<float>(std::sqrt(6.0 / (fan_in + fan_out)));
  std::uniform_real_distribution<float> u(-limit, limit);
  std::vector<float> w(static_cast<std::size_t>(cout * cin * kernel * kernel));
  for (auto& v : w) v = u(rng);
  weight = make_var(Tensor::from(ctx, {cout, cin, kernel, kernel}, w), true, name + ".weight");
  if (with_bias) bias = make_var(Tensor::zeros(ctx, {cout}), true, name + ".bias");
}

Var Conv2d::forward(Tape& tape, const Var& x) const { return fn::conv2d(tape, x, weight, bias, dilation); }

BatchNorm2d::BatchNorm2d(Context& ctx, std::string name, std::int64_t channels, bool scale, float momentum, float eps) {
  KP_REQUIRE(channels > 0, "BatchNorm2d '", name, "': channels must be positive, got ", channels);
  if (scale) gamma = make_var(Tensor::full(ctx, {channels}, 1.0f), true, name + ".gamma");
  beta = make_var(Tensor::zeros(ctx, {channels}), true, name + ".beta");
  state.running_mean = Tensor::zeros(ctx, {channels});
  state.running_var = Tensor::full(ctx, {channels}, 1.0f);
  state.momentum = momentum;
  state.eps = eps;
}

Var BatchNorm2d::forward(Tape& tape, const Var& x, bool training) {
  return fn::batch_norm(tape, x, gamma, beta, state, training);
}

Var BatchNorm2d::forward_leaky_relu_inplace(Tape& tape, const Var& x, bool training, float slope) {
  return fn::batch_norm_leaky_relu_inplace(tape, x, gamma, beta, state, training, slope);
}

}  // namespace kp::nn
