#version 450
#extension GL_GOOGLE_include_directive : require
// SGD with momentum for one tensor: g' = g * min(1, clip/||g||) (clip > 0);
// buf = momentum * buf + g';  w -= lr * buf   (buf unused when momentum == 0).
#include "common.glsl"

layout(push_constant) uniform Push {
  Floats w;
  Floats g;
  Floats buf;
  Floats norm_sq;
  uint n;
  float lr;
  float momentum;
  float clip;
} p;

void main() {
  const uint i = kp_flat_index();
  if (i >= p.n) return;
  float g = p.g.v[i];
  if (p.clip > 0.0) {
    const float norm = sqrt(p.norm_sq.v[0]);
    if (norm > p.clip) g *= p.clip / norm;
  }
  if (p.momentum != 0.0) {
    g = p.momentum * p.buf.v[i] + g;
    p.buf.v[i] = g;
  }
  p.w.v[i] -= p.lr * g;
}
