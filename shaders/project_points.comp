#version 450
#extension GL_GOOGLE_include_directive : require
// Points through 4x4 homogeneous maps, then the perspective divide:
//   h = M[b, v] (x[b, k], 1),  out[b, v, k] = (h0 / h3, h1 / h3)
// with |h3| held at >= 1e-6 (sign kept) so a point on a camera plane gives a large, finite value.
// MODE 0 forward (one invocation per (b, v, k)); MODE 1 backward to x (one per (b, k), summing
// over the V maps): dx (+)= sum_v g0 (M0 - u M3) / h3 + g1 (M1 - v M3) / h3 (first 3 columns).
#include "common.glsl"

layout(constant_id = 3) const int MODE = 0;

layout(push_constant) uniform Push {
  Floats m;   // [B, V, 4, 4]
  Floats x;   // [B, K, 3]
  Floats g;   // backward: dL/dout [B, V, K, 2]
  Floats o;   // forward: out [B, V, K, 2]; backward: dx [B, K, 3]
  uint batch;
  uint views;
  uint points;
  uint accumulate;
} p;

float guard(float w) { return abs(w) < 1e-6 ? (w < 0.0 ? -1e-6 : 1e-6) : w; }

void main() {
  const uint i = kp_flat_index();
  if (MODE == 0) {
    if (i >= p.batch * p.views * p.points) return;
    const uint k = i % p.points, bv = i / p.points, b = bv / p.views;
    const uint mb = bv * 16u, xb = (b * p.points + k) * 3u;
    const vec4 xh = vec4(p.x.v[xb], p.x.v[xb + 1], p.x.v[xb + 2], 1.0);
    const vec4 r0 = vec4(p.m.v[mb], p.m.v[mb + 1], p.m.v[mb + 2], p.m.v[mb + 3]);
    const vec4 r1 = vec4(p.m.v[mb + 4], p.m.v[mb + 5], p.m.v[mb + 6], p.m.v[mb + 7]);
    const vec4 r3 = vec4(p.m.v[mb + 12], p.m.v[mb + 13], p.m.v[mb + 14], p.m.v[mb + 15]);
    const float w = guard(dot(r3, xh));
    p.o.v[2 * i] = dot(r0, xh) / w;
    p.o.v[2 * i + 1] = dot(r1, xh) / w;
  } else {
    if (i >= p.batch * p.points) return;
    const uint k = i % p.points, b = i / p.points;
    const uint xb = i * 3u;
    const vec4 xh = vec4(p.x.v[xb], p.x.v[xb + 1], p.x.v[xb + 2], 1.0);
    vec3 d = vec3(0.0);
    for (uint v = 0; v < p.views; ++v) {
      const uint mb = (b * p.views + v) * 16u;
      const vec4 r0 = vec4(p.m.v[mb], p.m.v[mb + 1], p.m.v[mb + 2], p.m.v[mb + 3]);
      const vec4 r1 = vec4(p.m.v[mb + 4], p.m.v[mb + 5], p.m.v[mb + 6], p.m.v[mb + 7]);
      const vec4 r3 = vec4(p.m.v[mb + 12], p.m.v[mb + 13], p.m.v[mb + 14], p.m.v[mb + 15]);
      const float w = guard(dot(r3, xh));
      const float u = dot(r0, xh) / w, vv = dot(r1, xh) / w;
      const uint gi = ((b * p.views + v) * p.points + k) * 2u;
      d += (p.g.v[gi] * (r0.xyz - u * r3.xyz) + p.g.v[gi + 1] * (r1.xyz - vv * r3.xyz)) / w;
    }
    for (int c = 0; c < 3; ++c) p.o.v[xb + c] = p.accumulate != 0 ? p.o.v[xb + c] + d[c] : d[c];
  }
}
