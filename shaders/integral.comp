#version 450
#extension GL_GOOGLE_include_directive : require
// The integral head's coordinate expectation over probability maps p [N*C rows of H*W].
// Pixel (x, y) of a row has coordinate (x, y): column and row index in the map.
// MODE 0 forward (one workgroup per row): out[2r] = sum p*x, out[2r+1] = sum p*y
// MODE 1 backward (one invocation per element): dp (+)= g[2r]*x + g[2r+1]*y
#include "common.glsl"
#include "reduce_common.glsl"

layout(constant_id = 3) const int MODE = 0;

layout(push_constant) uniform Push {
  Floats prob;  // forward input
  Floats g;     // backward: dL/d(uv) [rows, 2]
  Floats o;     // forward: uv [rows, 2]; backward: dp
  uint rows;
  uint width;
  uint len;     // H*W
  uint accumulate;
} p;

void main() {
  if (MODE == 0) {
    const uint r = kp_flat_group();
    if (r >= p.rows) return;
    float su = 0.0, sv = 0.0;
    for (uint i = gl_LocalInvocationID.x; i < p.len; i += gl_WorkGroupSize.x) {
      const float w = p.prob.v[r * p.len + i];
      su += w * float(i % p.width);
      sv += w * float(i / p.width);
    }
    su = kp_workgroup_sum(su);
    sv = kp_workgroup_sum(sv);
    if (gl_LocalInvocationID.x == 0) {
      p.o.v[2 * r] = su;
      p.o.v[2 * r + 1] = sv;
    }
  } else {
    const uint i = kp_flat_index();
    if (i >= p.rows * p.len) return;
    const uint r = i / p.len;
    const uint l = i % p.len;
    const float d = p.g.v[2 * r] * float(l % p.width) + p.g.v[2 * r + 1] * float(l / p.width);
    p.o.v[i] = p.accumulate != 0 ? p.o.v[i] + d : d;
  }
}
