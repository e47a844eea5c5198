#version 450
#extension GL_GOOGLE_include_directive : require
// Batch norm, elementwise parts over x [N, C, H, W]; per-channel vectors have C entries.
// MODE 0 normalize:   y = (x - mean[c]) * invstd[c] * gamma[c] + beta[c]
// MODE 1 backward (batch statistics):
//   dx (+)= gamma*invstd * (dy - sum_dy[c]/M - xhat * invstd*sum_dy_xc[c]/M),  xhat = (x-mean)*invstd
// MODE 2 backward (running statistics, a per-channel affine map): dx (+)= dy * gamma * invstd
// MODE 3 input from output: x = mean + (y - beta) / (gamma*invstd), reading y from o's slot
//   (x 0 when gamma is 0), so that a training step need not keep the batch norm's input.
// gamma is 1 when HAS_GAMMA is false (the reference model has centre but no scale). With LEAKY,
// MODE 0 applies leaky ReLU (slope) to y and MODE 3 reads y through its inverse (slope > 0).
#include "common.glsl"

layout(constant_id = 3) const int MODE = 0;
layout(constant_id = 4) const bool HAS_GAMMA = false;
layout(constant_id = 5) const bool LEAKY = false;

layout(push_constant) uniform Push {
  Floats x;
  Floats dy;      // MODE 1, 2
  Floats o;       // y or dx
  Floats mean;
  Floats invstd;
  Floats gamma;
  Floats beta;    // MODE 0
  Floats sums;    // MODE 1: [2, C] = sum_dy, sum_dy_xc
  uint n;         // elements
  uint hw;
  uint channels;
  uint accumulate;
  float slope;    // LEAKY
} p;

void main() {
  const uint i = kp_flat_index();
  if (i >= p.n) return;
  const uint c = (i / p.hw) % p.channels;
  const float g = HAS_GAMMA ? p.gamma.v[c] : 1.0;
  const float is = p.invstd.v[c];
  float r;
  if (MODE == 0) {
    r = (p.x.v[i] - p.mean.v[c]) * is * g + p.beta.v[c];
    if (LEAKY && r < 0.0) r *= p.slope;
  } else if (MODE == 3) {
    float y = p.x.v[i];
    if (LEAKY && y < 0.0) y /= p.slope;
    const float gs = g * is;
    p.o.v[i] = p.mean.v[c] + (gs != 0.0 ? (y - p.beta.v[c]) / gs : 0.0);
    return;
  } else if (MODE == 1) {
    const float m = float(p.n / p.channels);
    const float xhat = (p.x.v[i] - p.mean.v[c]) * is;
    r = g * is * (p.dy.v[i] - p.sums.v[c] / m - xhat * is * p.sums.v[p.channels + c] / m);
  } else {
    r = p.dy.v[i] * g * is;
  }
  p.o.v[i] = p.accumulate != 0 ? p.o.v[i] + r : r;
}
