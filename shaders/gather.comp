#version 450
#extension GL_GOOGLE_include_directive : require
// Pixels of NCHW maps gathered at per-sample flat pixel indices, and the backward that adds the
// gradients back to the pixels. An index outside [0, H*W) gathers 0 and receives nothing.
// MODE 0 forward (one invocation per (n, c, p)): y[n, c, p] = x[n, c, idx[n, p]]
// MODE 1 links (one per (n, p)): link[n, p] = (the next q > p with the same index or P, whether p
//        is its index's first): the points sharing a pixel as a chain, so the backward sums them
//        in a fixed order without atomics (the same result every run, on every device)
// MODE 2 backward (one per (n, c, p), the chain heads only): dx[n, c, idx[n, p]] (+)= the sum of
//        dy over the chain; no two heads share a pixel, so no two invocations write one element
#include "common.glsl"

layout(constant_id = 3) const int MODE = 0;

layout(push_constant) uniform Push {
  Floats x;    // forward: [N, C, L]
  Floats y;    // forward: out [N, C, P]; backward: dy [N, C, P]
  Floats dx;   // backward: [N, C, L]
  Ints idx;    // [N, P]
  Ints link;   // [N, P, 2]
  uint n;
  uint c;
  uint l;      // H * W
  uint points;
  uint accumulate;
} p;

bool inside(int i) { return i >= 0 && uint(i) < p.l; }

void main() {
  const uint i = kp_flat_index();
  if (MODE == 1) {
    if (i >= p.n * p.points) return;
    const uint s = i / p.points, q = i % p.points;
    const int at = p.idx.v[i];
    uint next = p.points;
    for (uint k = q + 1; k < p.points; ++k)
      if (p.idx.v[s * p.points + k] == at) {
        next = k;
        break;
      }
    bool head = inside(at);
    for (uint k = 0; k < q && head; ++k)
      if (p.idx.v[s * p.points + k] == at) head = false;
    p.link.v[2 * i] = int(next);
    p.link.v[2 * i + 1] = head ? 1 : 0;
    return;
  }
  if (i >= p.n * p.c * p.points) return;
  const uint s = i / (p.c * p.points), ch = (i / p.points) % p.c, q = i % p.points;
  const int at = p.idx.v[s * p.points + q];
  if (MODE == 0) {
    p.y.v[i] = inside(at) ? p.x.v[(s * p.c + ch) * p.l + uint(at)] : 0.0;
    return;
  }
  if (p.link.v[2 * (s * p.points + q) + 1] == 0) return;
  float sum = 0.0;
  for (uint k = q; k < p.points; k = uint(p.link.v[2 * (s * p.points + k)])) sum += p.y.v[(s * p.c + ch) * p.points + k];
  const uint o = (s * p.c + ch) * p.l + uint(at);
  p.dx.v[o] = p.accumulate != 0 ? p.dx.v[o] + sum : sum;
}
