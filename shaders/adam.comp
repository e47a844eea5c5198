#version 450
#extension GL_GOOGLE_include_directive : require
// Adam step for one tensor, in TensorFlow's form (the reference trainer's):
//   g' = g * min(1, clip / ||g||)  (when clip > 0; ||g||^2 read from norm_sq, computed on device)
//   m = b1 m + (1-b1) g';  v = b2 v + (1-b2) g'^2;  w -= lr_t * m / (sqrt(v) + eps)
// with lr_t = lr * sqrt(1 - b2^t) / (1 - b1^t) computed on the host.
#include "common.glsl"

layout(push_constant) uniform Push {
  Floats w;
  Floats g;
  Floats m;
  Floats v;
  Floats norm_sq;
  uint n;
  float lr_t;
  float beta1;
  float beta2;
  float eps;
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
  const float m = p.beta1 * p.m.v[i] + (1.0 - p.beta1) * g;
  const float v = p.beta2 * p.v.v[i] + (1.0 - p.beta2) * g * g;
  p.m.v[i] = m;
  p.v.v[i] = v;
  p.w.v[i] -= p.lr_t * m / (sqrt(v) + p.eps);
}
