#version 450
#extension GL_GOOGLE_include_directive : require
// out = f(a, b) elementwise, optionally accumulated into out. OP (constant 3):
//   0 axpby      alpha*a + beta*b
//   1 mul        alpha*a*b
//   2 leaky      a > 0 ? a : alpha*a                 (leaky ReLU forward, a = x)
//   3 leaky_bwd  a > 0 ? b : alpha*b                 (a = x, b = dL/dy)
#include "common.glsl"

layout(constant_id = 3) const int OP = 0;

layout(push_constant) uniform Push {
  Floats a;
  Floats b;
  Floats o;
  uint n;
  float alpha;
  float beta;
  uint accumulate;
} p;

void main() {
  const uint i = kp_flat_index();
  if (i >= p.n) return;
  const float a = p.a.v[i];
  float r;
  if (OP == 0) r = p.alpha * a + p.beta * p.b.v[i];
  else if (OP == 1) r = p.alpha * a * p.b.v[i];
  else if (OP == 2) r = a > 0.0 ? a : p.alpha * a;
  else r = a > 0.0 ? p.b.v[i] : p.alpha * p.b.v[i];
  p.o.v[i] = p.accumulate != 0 ? p.o.v[i] + r : r;
}
