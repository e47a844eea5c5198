// CPU references of every GPU op: plain loops in double precision, written for clarity, not
// speed. Tests compare the kernels against them and check their gradients against finite
// differences.
#pragma once

#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "engine/tensor.h"

namespace kp::ref {

struct Array {
  Shape shape;
  std::vector<double> v;

  Array() = default;
  explicit Array(const Shape& s, double fill = 0.0);
  static Array from(const Shape& s, std::span<const float> values);
  std::vector<float> to_float() const;
  std::int64_t numel() const { return static_cast<std::int64_t>(v.size()); }
  std::int64_t dim(int i) const { return shape[i]; }
  // NCHW element.
  double& at(std::int64_t n, std::int64_t c, std::int64_t y, std::int64_t x);
  double at(std::int64_t n, std::int64_t c, std::int64_t y, std::int64_t x) const;
};

// conv2d: stride 1, 'same' zero padding d*(K-1)/2, K odd. bias may be null.
Array conv2d(const Array& x, const Array& w, const Array* bias, int dilation);
struct Conv2dGrads {
  Array dx, dw, db;
};
Conv2dGrads conv2d_backward(const Array& x, const Array& w, const Array& dy, int dilation);

// Batch norm (see engine/ops/batchnorm.h for the conventions).
struct BatchNormForward {
  Array y, mean, var, invstd;  // var biased
};
BatchNormForward batch_norm_train(const Array& x, const Array* gamma, const Array& beta, double eps);
Array batch_norm_eval(const Array& x, const Array* gamma, const Array& beta, const Array& running_mean,
                      const Array& running_var, double eps);
// running = momentum*running + (1-momentum)*batch, with the unbiased batch variance.
void batch_norm_update_running(Array& running_mean, Array& running_var, const BatchNormForward& f, double momentum,
                               std::int64_t count);
struct BatchNormGrads {
  Array dx, dgamma, dbeta;
};
BatchNormGrads batch_norm_backward_train(const Array& x, const Array* gamma, const BatchNormForward& f,
                                         const Array& dy);
BatchNormGrads batch_norm_backward_eval(const Array& x, const Array* gamma, const Array& running_mean,
                                        const Array& running_var, double eps, const Array& dy);

Array leaky_relu(const Array& x, double slope);
Array leaky_relu_backward(const Array& x, const Array& dy, double slope);

Array concat_channels(const std::vector<Array>& parts);
std::vector<Array> concat_channels_backward(const Array& dy, const std::vector<std::int64_t>& channels);

// x[:, :, top:top+h, left:left+w], and its backward (dy placed in zeros of x's shape).
Array crop_spatial(const Array& x, std::int64_t top, std::int64_t left, std::int64_t h, std::int64_t w);
Array crop_spatial_backward(const Array& dy, const Shape& x_shape, std::int64_t top, std::int64_t left);

Array spatial_softmax(const Array& x);
Array spatial_softmax_backward(const Array& y, const Array& dy);
Array expect_grid(const Array& prob);  // [N, C, 2]
Array expect_grid_backward(const Array& duv, const Shape& prob_shape);
Array expect_map(const Array& prob, const Array& m);  // [N, C]
std::pair<Array, Array> expect_map_backward(const Array& prob, const Array& m, const Array& de);
Array spatial_mean(const Array& x);  // [N, C]
Array spatial_mean_backward(const Array& dy, const Shape& x_shape);

// m [B, V, 4, 4], x [B, K, 3] -> [B, V, K, 2] (h0/h3, h1/h3); backward to x.
Array project_points(const Array& m, const Array& x);
Array project_points_backward(const Array& m, const Array& x, const Array& g);
// Row minima of [R, L] and the gradient to the first minimum.
Array row_min(const Array& x);
Array row_min_backward(const Array& x, const Array& g);
// x [N, C, H, W] at flat pixel indices idx [N * points] -> [N, C, 1, points] (0 outside the map),
// and the backward: each point's dy added to its pixel.
Array gather_pixels(const Array& x, const std::vector<int>& idx, std::int64_t points);
Array gather_pixels_backward(const std::vector<int>& idx, const Array& dy, const Shape& x_shape);
// y = x * scale[c] + shift[c] on NCHW.
Array channel_affine(const Array& x, const Array& scale, const Array& shift);

Array axpby(const Array& a, double alpha, const Array& b, double beta);
Array mul(const Array& a, const Array& b);
double sum(const Array& x);
double sum_squares(const Array& x);

// One optimizer step in place (weight decay gradient 2*wd*w, per-tensor clip by norm).
void adam_step(Array& w, Array g, Array& m, Array& v, std::int64_t t, double lr, double beta1, double beta2, double eps,
               double clip, double weight_decay);
void sgd_step(Array& w, Array g, Array& buf, double lr, double momentum, double clip, double weight_decay);

}  // namespace kp::ref
