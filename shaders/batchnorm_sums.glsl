// Batch norm's per-plane sums over x [N, C, H, W]: one workgroup per (n, c) plane, two adjacent
// elements per 64-bit load with PAIRS (see batchnorm.glsl). The caller sums the planes over n.
// MODE 0 mean:        o[n, c] = sum x
// MODE 1 variance:    o[n, c] = sum (x - mean[c])^2
// MODE 2 backward:    o[n, 0, c] = sum dy,  o[n, 1, c] = sum dy * (x - mean[c])
// MODE 3 backward of leaky(bn(x)) from its output y (in the x slot) and dy: the same two sums of
//   dz = leaky'(y) * dy, with x - mean = (leaky^-1(y) - beta) / (gamma * invstd) (0 when gamma is 0)
// MODE 4 moments:     o[n, 0, c] = the plane's mean, o[n, 1, c] = its sum of squared deviations, in
//   one pass: sums of x - s and (x - s)^2 with s the plane's first element (near its values, so the
//   difference of squares does not cancel); batchnorm_stats MODE 5 merges the planes.
#include "common.glsl"
#include "pairs.glsl"
#include "reduce_common.glsl"

layout(constant_id = 3) const int MODE = 0;
layout(constant_id = 4) const bool HAS_GAMMA = false;
layout(constant_id = 5) const bool PAIRS = false;  // hw even, x and dy 8-byte aligned

layout(push_constant) uniform Push {
  Floats x;
  Floats dy;      // MODE 2, 3
  Floats o;
  Floats mean;    // MODE 1, 2
  Floats invstd;  // MODE 3
  Floats gamma;   // MODE 3
  Floats beta;    // MODE 3
  uint rows;      // N * C
  uint hw;
  uint channels;
  float slope;    // MODE 3
} p;

float mean_, beta_, inv_gs_;

// Adds element (v, d)'s terms to the two sums.
void add(float v, float d, inout float s1, inout float s2) {
  if (MODE == 0) {
    s1 += v;
  } else if (MODE == 1) {
    s1 += (v - mean_) * (v - mean_);
  } else if (MODE == 2) {
    s1 += d;
    s2 += d * (v - mean_);
  } else if (MODE == 4) {
    const float e = v - mean_;
    s1 += e;
    s2 += e * e;
  } else {
    const bool neg = v <= 0.0;
    const float dz = neg ? d * p.slope : d;
    const float z = neg ? v / p.slope : v;
    s1 += dz;
    s2 += dz * (z - beta_) * inv_gs_;
  }
}

void main() {
  const uint row = kp_flat_group();
  if (row >= p.rows) return;  // uniform over the workgroup
  const uint c = row % p.channels;
  const uint base = row * p.hw;
  mean_ = (MODE == 1 || MODE == 2) ? p.mean.v[c] : MODE == 4 ? p.x.v[base] : 0.0;
  if (MODE == 3) {
    const float gs = (HAS_GAMMA ? p.gamma.v[c] : 1.0) * p.invstd.v[c];
    inv_gs_ = gs != 0.0 ? 1.0 / gs : 0.0;
    beta_ = p.beta.v[c];
  }
  const bool uses_dy = MODE == 2 || MODE == 3;
  float s1 = 0.0, s2 = 0.0;
  if (PAIRS) {
    for (uint j = 2u * gl_LocalInvocationID.x; j < p.hw; j += 2u * gl_WorkGroupSize.x) {
      const vec2 v = load_pair(p.x, base + j);
      const vec2 d = uses_dy ? load_pair(p.dy, base + j) : vec2(0.0);
      add(v.x, d.x, s1, s2);
      add(v.y, d.y, s1, s2);
    }
  } else {
    for (uint j = gl_LocalInvocationID.x; j < p.hw; j += gl_WorkGroupSize.x)
      add(p.x.v[base + j], uses_dy ? p.dy.v[base + j] : 0.0, s1, s2);
  }
  const float t1 = kp_workgroup_sum(s1);
  const float t2 = MODE >= 2 ? kp_workgroup_sum(s2) : 0.0;
  if (gl_LocalInvocationID.x != 0) return;
  if (MODE < 2) {
    p.o.v[row] = t1;
  } else {
    const uint n = row / p.channels;
    const float m = float(p.hw);
    p.o.v[2u * n * p.channels + c] = MODE == 4 ? mean_ + t1 / m : t1;
    p.o.v[(2u * n + 1u) * p.channels + c] = MODE == 4 ? max(t2 - t1 * t1 / m, 0.0) : t2;
  }
}
