// The error a correct Vulkan device may make in fp32, per output element, and the check of a
// kernel's output against its double-precision reference at that bound.
//
// The rules (Vulkan spec, "Precision and Operation of SPIR-V Instructions"): +, - and * are
// correctly rounded, but a*b + c may be fused into one rounding (FMA contraction) and a sum may
// run in any order; denormals may be flushed to zero; x / y is within 2.5 ULP, exp(x) within
// 3 + 2|x| ULP, inversesqrt within 2 ULP, sqrt inherits 1 / inversesqrt. Lavapipe rounds far
// better than that; a GPU need not.
//
// An output computed with `terms` roundings on its way (a K-term dot product: K; each further
// add, multiply or rounded constant: one more) and inexact builtins worth `ulps` ULP differs from
// the exact value of the same expression by at most
//     gamma(terms + 2 ulps) * magnitude + terms * 2^-126,      gamma(n) = n u / (1 - n u),
// u = 2^-24, where `magnitude` is the expression evaluated on absolute values (Higham, "Accuracy
// and Stability of Numerical Algorithms", 3.1 and 3.5: the bound holds for any summation order,
// fused or not; one ULP is at most 2u relative) and the last part allows for flushed denormals.
// The bound is per element: one wrong element fails it, where a norm over the whole tensor can
// average it away.
#pragma once

#include <gtest/gtest.h>

#include <vector>

#include "engine/ref/reference.h"
#include "engine/tensor.h"

namespace kp::test {

namespace fp32 {
constexpr double kRoundoff = 0x1p-24;
constexpr double kMinNormal = 0x1p-126;
constexpr double kDivide = 2.5;       // ULP
constexpr double kInverseSqrt = 2.0;  // ULP
constexpr double kSqrt = 4.5;         // ULP: 1 / inversesqrt, a division after an inversesqrt
inline double exp_ulps(double max_abs_argument) { return 3 + 2 * max_abs_argument; }
}  // namespace fp32

struct Fp32Bound {
  double terms = 1;
  double ulps = 0;
  ref::Array magnitude;
  double at(std::size_t i) const;  // the bound on element i
};

// Element-wise |x|, and an array's values rounded to float (what a device tensor holds).
ref::Array abs(const ref::Array& a);
ref::Array float_exact(ref::Array a);

// An exact result (a copy, a minimum): the device must return the reference's value.
Fp32Bound exact(const ref::Array& want);
// `ops` correctly rounded operations on values no larger than the result (a product, a scaling).
Fp32Bound rounded(const ref::Array& want, double ops = 1);

// Every element within its bound; on failure, how many are not, the worst one and its index.
::testing::AssertionResult within_fp32(const std::vector<float>& got, const ref::Array& want, const Fp32Bound& bound);
::testing::AssertionResult within_fp32(const Tensor& got, const ref::Array& want, const Fp32Bound& bound);

#define EXPECT_FP32(got, want, bound) EXPECT_TRUE(::kp::test::within_fp32((got), (want), (bound)))

// ---- The bounds of the engine's kernel families (tests/engine/fp32_bound.cpp) ----

// Sums of `terms` products: the magnitude is the same linear map of absolute values.
inline Fp32Bound sums(double terms, ref::Array magnitude, double ulps = 0) {
  return {terms, ulps, std::move(magnitude)};
}

// Convolution (stride 1, 'same'): forward with bias, backward data, weight and bias.
Fp32Bound conv2d_bound(const ref::Array& x, const ref::Array& w, const ref::Array* bias, int dilation);
struct Conv2dGradBounds {
  Fp32Bound dx, dw, db;
};
Conv2dGradBounds conv2d_backward_bounds(const ref::Array& x, const ref::Array& w, const ref::Array& dy, int dilation);

// The spatial softmax of logits [N, C, H, W] per channel, and its backward from p (exact floats).
Fp32Bound spatial_softmax_bound(const ref::Array& logits);
Fp32Bound spatial_softmax_backward_bound(const ref::Array& p, const ref::Array& dy);

// project_points: y = h0 / h3 with h = m [x, 1]; and its backward.
Fp32Bound project_points_bound(const ref::Array& m, const ref::Array& x);
Fp32Bound project_points_backward_bound(const ref::Array& m, const ref::Array& x, const ref::Array& g);

// Batch norm in training: the one-pass statistics (each plane's sums about its first element,
// merged per channel), y, and the backward from x and dy (gamma may be null).
// The running statistics' update from `running_mean` and `running_var` (before it) when given.
struct BatchNormBounds {
  Fp32Bound y, mean, invstd, dx, dgamma, dbeta, running_mean, running_var;
};
BatchNormBounds batch_norm_train_bounds(const ref::Array& x, const ref::Array* gamma, const ref::Array& beta,
                                        double eps, const ref::Array& dy, const ref::Array* running_mean = nullptr,
                                        const ref::Array* running_var = nullptr, double momentum = 0);
// Batch norm at inference (running statistics), forward and backward.
BatchNormBounds batch_norm_eval_bounds(const ref::Array& x, const ref::Array* gamma, const ref::Array& beta,
                                       const ref::Array& running_mean, const ref::Array& running_var, double eps,
                                       const ref::Array& dy);

}  // namespace kp::test
