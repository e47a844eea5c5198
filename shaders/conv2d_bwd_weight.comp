#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
// Weight gradient of conv2d.comp, split over chunks of output pixels (flattened over n, y, x,
// starting at pixel_begin, one chunk per workgroup z):
//   part[chunk, co, ci, t] = sum_{pixels of chunk} dy[n, co, y, x] * x[n, ci, y + dy_t, x + dx_t]
// (the chunks are then summed by reduce_leading.comp into dw [Cout, Cin, K, K]).
// Each invocation owns one input channel and COB output channels for all K*K taps; the pixel
// loop is uniform across the workgroup, so the padding checks are too. The COB values of dy at a
// pixel are the same for every lane: with SG > 0 the lanes of a subgroup load SG of them each
// and share them by subgroupShuffle (see conv2d.comp for why).
// Launch: local (LX, 1, 1), LX a multiple of SG; groups (ceil(Cin/LX), ceil(Cout/COB), chunks).
#include "common.glsl"

layout(constant_id = 3) const int K = 3;
layout(constant_id = 4) const int COB = 8;   // a multiple of SG when SG > 0
layout(constant_id = 5) const int SG = 0;
const int SGS = SG > 0 ? SG : 1;

layout(push_constant) uniform Push {
  Floats x;
  Floats dy;
  Floats part;
  uint n;
  uint cin;
  uint cout;
  uint h;
  uint width;
  int dilation;
  uint pixels_per_chunk;  // at most kMaxLoopTrips / 4: the pixel loop is this kernel's only loop
  uint pixel_begin;
  uint pixel_end;
} p;

void main() {
  const uint ci = gl_WorkGroupID.x * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
  const uint co0 = gl_WorkGroupID.y * COB;
  const uint chunk = gl_WorkGroupID.z;
  const uint hw = p.h * p.width;
  const uint begin = p.pixel_begin + chunk * p.pixels_per_chunk;
  const uint end = min(begin + p.pixels_per_chunk, p.pixel_end);
  const uint cic = min(ci, p.cin - 1);  // idle lanes read a valid channel and write nothing
  const int r = K / 2;
  const int W = int(p.width), H = int(p.h);

  float acc[K * K][COB];
  for (int t = 0; t < K * K; ++t)
    for (int j = 0; j < COB; ++j) acc[t][j] = 0.0;

  for (uint q = begin; q < end; ++q) {
    const uint b = q / hw;
    const uint s = q % hw;
    const int y = int(s / p.width), x = int(s % p.width);
    float g[COB];
    if (SG > 0) {
      for (int k = 0; k < COB / SGS; ++k) {
        const uint co = min(co0 + uint(k * SGS) + gl_SubgroupInvocationID, p.cout - 1);
        const float mine = p.dy.v[(b * p.cout + co) * hw + s];
        for (int j = 0; j < SGS; ++j) g[k * SGS + j] = subgroupShuffle(mine, uint(j));
      }
    } else {
      for (int j = 0; j < COB; ++j) {
        const uint co = min(co0 + uint(j), p.cout - 1);
        g[j] = p.dy.v[(b * p.cout + co) * hw + s];
      }
    }
    const uint xb = (b * p.cin + cic) * hw;
    for (int ky = 0; ky < K; ++ky) {
      const int yy = y + (ky - r) * p.dilation;
      if (yy < 0 || yy >= H) continue;
      for (int kx = 0; kx < K; ++kx) {
        const int xx = x + (kx - r) * p.dilation;
        if (xx < 0 || xx >= W) continue;
        const float v = p.x.v[xb + uint(yy * W + xx)];
        for (int j = 0; j < COB; ++j) acc[ky * K + kx][j] = fma(v, g[j], acc[ky * K + kx][j]);
      }
    }
  }

  if (ci >= p.cin) return;
  const uint kk = uint(K * K);
  const uint base = chunk * p.cout * p.cin * kk;
  for (int j = 0; j < COB; ++j) {
    const uint co = co0 + uint(j);
    if (co >= p.cout) break;
    for (int t = 0; t < K * K; ++t) p.part.v[base + (co * p.cin + ci) * kk + uint(t)] = acc[t][j];
  }
}
