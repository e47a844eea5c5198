#version 450
#extension GL_GOOGLE_include_directive : require
// One workgroup per row: out[r] (+)= scale * sum over the row of f(a, b, m). Rows are `len`
// consecutive elements of a flat array of `total` (the last row may be shorter). MODE:
//   0 a    1 a*b    2 a*a    3 (a-m)^2    4 (a-m)*b      with m = m[r % channels]
#include "common.glsl"
#include "reduce_common.glsl"

layout(constant_id = 3) const int MODE = 0;

layout(push_constant) uniform Push {
  Floats a;
  Floats b;
  Floats m;
  Floats o;
  uint rows;
  uint len;
  uint total;
  uint channels;
  float scale;
  uint accumulate;
} p;

void main() {
  const uint r = kp_flat_group();
  if (r >= p.rows) return;  // uniform over the workgroup
  const uint begin = r * p.len;
  const uint end = min(begin + p.len, p.total);
  const float mean = (MODE == 3 || MODE == 4) ? p.m.v[r % p.channels] : 0.0;
  float acc = 0.0;
  for (uint i = begin + gl_LocalInvocationID.x; i < end; i += gl_WorkGroupSize.x) {
    const float a = p.a.v[i];
    if (MODE == 0) acc += a;
    else if (MODE == 1) acc += a * p.b.v[i];
    else if (MODE == 2) acc += a * a;
    else if (MODE == 3) acc += (a - mean) * (a - mean);
    else acc += (a - mean) * p.b.v[i];
  }
  const float s = kp_workgroup_sum(acc);
  if (gl_LocalInvocationID.x == 0) {
    const float v = p.scale * s;
    p.o.v[r] = p.accumulate != 0 ? p.o.v[r] + v : v;
  }
}
