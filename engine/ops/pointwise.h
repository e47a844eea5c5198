// Elementwise ops on same-shape tensors (shaders/elementwise.comp).
#pragma once

#include "engine/ops/launch.h"

namespace kp::ops {

// out (+)= alpha*a + beta*b. b may be undefined when beta == 0.
void axpby(const Tensor& a, float alpha, const Tensor& b, float beta, const Out& out);
// out (+)= alpha*a*b.
void mul_into(const Tensor& a, const Tensor& b, float alpha, const Out& out);

Tensor add(const Tensor& a, const Tensor& b);
Tensor sub(const Tensor& a, const Tensor& b);
Tensor mul(const Tensor& a, const Tensor& b);
Tensor scale(const Tensor& a, float alpha);

// Leaky ReLU: y = x > 0 ? x : slope*x, and dx (+)= x > 0 ? dy : slope*dy.
Tensor leaky_relu(const Tensor& x, float slope);
void leaky_relu_backward(const Tensor& x, const Tensor& dy, float slope, const Out& dx);

}  // namespace kp::ops
