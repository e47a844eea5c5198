#version 450
#extension GL_GOOGLE_include_directive : require
// Softmax over each row of `len` elements (the H*W of one channel), one workgroup per row.
// MODE 0 forward:  y = exp(x - max) / sum exp(x - max)
// MODE 1 backward: dx (+)= y * (dy - sum(dy * y))
#include "common.glsl"
#include "reduce_common.glsl"

layout(constant_id = 3) const int MODE = 0;

layout(push_constant) uniform Push {
  Floats x;   // forward: x; backward: y
  Floats dy;  // backward
  Floats o;   // forward: y; backward: dx
  uint rows;
  uint len;
  uint accumulate;
} p;

void main() {
  const uint r = kp_flat_group();
  if (r >= p.rows) return;
  const uint base = r * p.len;
  const uint lid = gl_LocalInvocationID.x;
  const uint step = gl_WorkGroupSize.x;
  if (MODE == 0) {
    float mx = -3.402823466e38;
    for (uint i = lid; i < p.len; i += step) mx = max(mx, p.x.v[base + i]);
    mx = kp_workgroup_max(mx);
    float s = 0.0;
    for (uint i = lid; i < p.len; i += step) s += exp(p.x.v[base + i] - mx);
    s = kp_workgroup_sum(s);
    const float inv = 1.0 / s;
    for (uint i = lid; i < p.len; i += step) p.o.v[base + i] = exp(p.x.v[base + i] - mx) * inv;
  } else {
    float s = 0.0;
    for (uint i = lid; i < p.len; i += step) s += p.dy.v[base + i] * p.x.v[base + i];
    s = kp_workgroup_sum(s);
    for (uint i = lid; i < p.len; i += step) {
      const float g = p.x.v[base + i] * (p.dy.v[base + i] - s);
      p.o.v[base + i] = p.accumulate != 0 ? p.o.v[base + i] + g : g;
    }
  }
}
