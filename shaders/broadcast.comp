#version 450
#extension GL_GOOGLE_include_directive : require
// out[i] (+)= alpha * s[i / len] * (HAS_A ? a[i] : 1): spreads one value per row of `len`
// elements over the row (backward of row reductions).
#include "common.glsl"

layout(constant_id = 3) const bool HAS_A = false;

layout(push_constant) uniform Push {
  Floats s;
  Floats a;
  Floats o;
  uint n;
  uint len;
  float alpha;
  uint accumulate;
} p;

void main() {
  const uint i = kp_flat_index();
  if (i >= p.n) return;
  float v = p.alpha * p.s.v[i / p.len];
  if (HAS_A) v *= p.a.v[i];
  p.o.v[i] = p.accumulate != 0 ? p.o.v[i] + v : v;
}
