#version 450
#extension GL_GOOGLE_include_directive : require
// Measures the device's fp32 FMA throughput: each invocation runs CHAINS independent vec4 FMA
// chains of `iterations` steps (2 * 4 * CHAINS * iterations FLOP) and stores one value so that
// nothing is optimized away. Enough chains hide the FMA latency on CPU devices too.
#include "common.glsl"

layout(constant_id = 3) const int CHAINS = 16;

layout(push_constant) uniform Push {
  Floats o;
  uint iterations;
  float a;
  float b;
} p;

void main() {
  const uint i = kp_flat_index();
  vec4 s[CHAINS];
  // Distinct values in every component and chain, so no two FMAs can be merged by the compiler.
  for (int c = 0; c < CHAINS; ++c) s[c] = vec4(float(i) * 1e-9 + 0.01 * float(c)) + vec4(0.0, 1e-3, 2e-3, 3e-3);
  const vec4 a = vec4(p.a) + vec4(0.0, 1e-4, 2e-4, 3e-4), b = vec4(p.b) + vec4(0.0, 1e-5, 2e-5, 3e-5);
  for (uint k = 0; k < p.iterations; ++k)
    for (int c = 0; c < CHAINS; ++c) s[c] = fma(s[c], a, b);
  vec4 t = vec4(0.0);
  for (int c = 0; c < CHAINS; ++c) t += s[c];
  p.o.v[i] = dot(t, vec4(1.0));
}
