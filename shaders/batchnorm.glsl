// Batch norm, elementwise parts over x [N, C, H, W]; per-channel vectors have C entries. One
// workgroup per (n, c) plane, so the channel and its statistics are loaded once per invocation
// (not per element, with two integer divisions each), and with PAIRS two adjacent elements come
// in one 64-bit load (pairs.glsl): on lavapipe every load is a loop over the lanes, and these
// kernels are nothing but loads.
// MODE 0 normalize:   y = (x - mean[c]) * invstd[c] * gamma[c] + beta[c]
// MODE 1 backward (batch statistics):
//   dx (+)= gamma*invstd * (dy - sum_dy[c]/M - xhat * invstd*sum_dy_xc[c]/M),  xhat = (x-mean)*invstd
// MODE 2 backward (running statistics, a per-channel affine map): dx (+)= dy * gamma * invstd
// MODE 3 input from output: x = mean + (y - beta) / (gamma*invstd), reading y from the x slot
//   (x = mean when gamma is 0), so that a training step need not keep the batch norm's input.
// gamma is 1 when HAS_GAMMA is false (the reference model has centre but no scale). With LEAKY,
// MODE 0 applies leaky ReLU (slope) to y; MODES 1-3 read the activated output y in the x slot and
// go through the activation's inverse and backward: the backward of leaky(bn(x)) from y and dy alone.
#include "common.glsl"
#include "pairs.glsl"

layout(constant_id = 3) const int MODE = 0;
layout(constant_id = 4) const bool HAS_GAMMA = false;
layout(constant_id = 5) const bool LEAKY = false;
layout(constant_id = 6) const bool PAIRS = false;       // hw even, every tensor 8-byte aligned
layout(constant_id = 7) const bool ACCUMULATE = false;  // o += result (MODES 1, 2)

layout(push_constant) uniform Push {
  Floats x;       // x, or y with LEAKY in MODES 1-3
  Floats dy;      // MODE 1, 2
  Floats o;       // y, dx or x
  Floats mean;
  Floats invstd;
  Floats gamma;
  Floats beta;    // MODE 0, 3, and 1-2 with LEAKY
  Floats sums;    // MODE 1: [2, C] = sum_dy, sum_dy_xc
  uint rows;      // N * C
  uint hw;
  uint channels;
  float count;    // N * H * W
  float slope;    // LEAKY
} p;

float g_, is_, mean_, beta_, s1_, s2_;

// x from the activated output y (LEAKY), or x itself.
float pre_activation(float v) { return (LEAKY && v < 0.0) ? v / p.slope : v; }

float apply(float v, float d) {
  if (MODE == 0) {
    const float r = (v - mean_) * is_ * g_ + beta_;
    return (LEAKY && r < 0.0) ? r * p.slope : r;
  }
  const float gs = g_ * is_;
  if (MODE == 3) return mean_ + (gs != 0.0 ? (pre_activation(v) - beta_) / gs : 0.0);
  // MODES 1, 2: the gradient reaching the batch norm's output, then through it.
  const float dz = (LEAKY && v <= 0.0) ? d * p.slope : d;
  if (MODE == 2) return dz * gs;
  float xhat;
  if (LEAKY) xhat = g_ != 0.0 ? (pre_activation(v) - beta_) / g_ : 0.0;
  else xhat = (v - mean_) * is_;
  return gs * (dz - s1_ - xhat * is_ * s2_);
}

void main() {
  const uint row = kp_flat_group();
  if (row >= p.rows) return;  // uniform over the workgroup
  const uint c = row % p.channels;
  g_ = HAS_GAMMA ? p.gamma.v[c] : 1.0;
  is_ = p.invstd.v[c];
  mean_ = (MODE == 2 || (LEAKY && MODE == 1)) ? 0.0 : p.mean.v[c];
  beta_ = (MODE == 0 || MODE == 3 || (LEAKY && MODE == 1)) ? p.beta.v[c] : 0.0;
  s1_ = MODE == 1 ? p.sums.v[c] / p.count : 0.0;
  s2_ = MODE == 1 ? p.sums.v[p.channels + c] / p.count : 0.0;
  const bool uses_dy = MODE == 1 || MODE == 2;
  const bool uses_x = MODE != 2 || LEAKY;  // the affine backward needs only dy
  const uint base = row * p.hw;
  if (PAIRS) {
    for (uint j = 2u * gl_LocalInvocationID.x; j < p.hw; j += 2u * gl_WorkGroupSize.x) {
      const vec2 v = uses_x ? load_pair(p.x, base + j) : vec2(0.0);
      const vec2 d = uses_dy ? load_pair(p.dy, base + j) : vec2(0.0);
      vec2 r = vec2(apply(v.x, d.x), apply(v.y, d.y));
      if (ACCUMULATE) r += load_pair(p.o, base + j);
      store_pair(p.o, base + j, r);
    }
  } else {
    for (uint j = gl_LocalInvocationID.x; j < p.hw; j += gl_WorkGroupSize.x) {
      const uint i = base + j;
      float r = apply(uses_x ? p.x.v[i] : 0.0, uses_dy ? p.dy.v[i] : 0.0);
      if (ACCUMULATE) r += p.o.v[i];
      p.o.v[i] = r;
    }
  }
}
