#version 450
#extension GL_GOOGLE_include_directive : require
// Minimum of each row of `len` values, and its backward to the first minimum.
// MODE 0 forward (one invocation per row): out[r] = min_j a[r, j], arg[r] = its j
// MODE 1 backward (one per element): dx[r, j] (+)= j == arg[r] ? g[r] : 0
#include "common.glsl"

layout(constant_id = 3) const int MODE = 0;

layout(push_constant) uniform Push {
  Floats a;    // forward input
  Floats g;    // backward: dL/dout [rows]
  Floats o;    // forward: out [rows]; backward: dx [rows, len]
  Ints arg;    // [rows]
  uint rows;
  uint len;
  uint accumulate;
} p;

void main() {
  const uint i = kp_flat_index();
  if (MODE == 0) {
    if (i >= p.rows) return;
    float best = p.a.v[i * p.len];
    int at = 0;
    for (uint j = 1; j < p.len; ++j) {
      const float v = p.a.v[i * p.len + j];
      if (v < best) {
        best = v;
        at = int(j);
      }
    }
    p.o.v[i] = best;
    p.arg.v[i] = at;
  } else {
    if (i >= p.rows * p.len) return;
    const uint r = i / p.len;
    const float d = int(i % p.len) == p.arg.v[r] ? p.g.v[r] : 0.0;
    p.o.v[i] = p.accumulate != 0 ? p.o.v[i] + d : d;
  }
}
