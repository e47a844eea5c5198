#version 450
#extension GL_GOOGLE_include_directive : require
// Sum over the leading axis of a [K, M] array: out[m] (+)= scale * sum_k a[k*M + m].
#include "common.glsl"

layout(push_constant) uniform Push {
  Floats a;
  Floats o;
  uint k;
  uint m;
  float scale;
  uint accumulate;
} p;

void main() {
  const uint j = kp_flat_index();
  if (j >= p.m) return;
  float acc = 0.0;
  for (uint i = 0; i < p.k; ++i) acc += p.a.v[i * p.m + j];
  const float v = p.scale * acc;
  p.o.v[j] = p.accumulate != 0 ? p.o.v[j] + v : v;
}
