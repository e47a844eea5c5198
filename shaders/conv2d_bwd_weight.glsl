// Weight gradient of the direct convolution (shaders/conv2d_direct.glsl), split over chunks of output pixels (flattened over n, y, x,
// starting at pixel_begin, one chunk per workgroup z):
//   part[chunk, co, ci, t] = sum_{pixels of chunk} dy[n, co, y, x] * x[n, ci, y + dy_t, x + dx_t]
// (the chunks are then summed by reduce_leading.comp into dw [Cout, Cin, K, K]).
// Each invocation owns one input channel and COB output channels for all K*K taps; the pixel
// loop is uniform across the workgroup, so the padding checks are too. The COB values of dy at a
// pixel are the same for every lane: with SG > 0 the lanes of a subgroup load SG of them each
// and share them by subgroupShuffle (see conv2d_direct.glsl for why).
// With PAIRS (the wide variant, conv2d_bwd_weight_wide.comp) each iteration takes two adjacent
// pixels of one row, whose dy and x values come in 64-bit pairs (shaders/pairs.glsl): half the
// loads per FMA. The host sets it only when every pair is 8-byte aligned: even width, even
// column offsets (dilation even or K = 1), even chunk bounds, aligned tensors.
// The body of conv2d_bwd_weight.comp and conv2d_bwd_weight_wide.comp.
// Launch: local (LX, 1, 1), LX a multiple of SG; groups (ceil(Cin/LX), ceil(Cout/COB), chunks).
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#include "common.glsl"
#include "pairs.glsl"

layout(constant_id = 3) const int K = 3;
layout(constant_id = 4) const int COB = 8;   // a multiple of SG when SG > 0
layout(constant_id = 5) const int SG = 0;
layout(constant_id = 6) const int PAIRS = 0;  // two pixels per iteration (see above)
const int SGS = SG > 0 ? SG : 1;
const int NG = COB / SGS;
const int PP = PAIRS != 0 ? 2 : 1;  // pixels per iteration

// f.v[i] and, with PAIRS, f.v[i + 1] (else 0).
vec2 load_pixels(Floats f, uint i) { return PAIRS != 0 ? load_pair(f, i) : vec2(f.v[i], 0.0); }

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

  // Channels in NG groups of SGS (one shared load each); every register array is indexed by loop
  // induction variables only, so NIR unrolls every loop (see conv2d_direct.glsl).
  float acc[K][K][NG][SGS];
  for (int ky = 0; ky < K; ++ky)
    for (int kx = 0; kx < K; ++kx)
      for (int k = 0; k < NG; ++k)
        for (int j = 0; j < SGS; ++j) acc[ky][kx][k][j] = 0.0;

  for (uint q = begin; q < end; q += uint(PP)) {
    const uint b = q / hw;
    const uint s = q % hw;
    const int y = int(s / p.width), x = int(s % p.width);
    float g[NG][SGS][PP];  // dy of pixels s (and s + 1)
    for (int k = 0; k < NG; ++k) {
      // SG > 0: this lane loads channel k*SG + lane and the subgroup shares it; else one channel.
      const uint co = min(co0 + uint(k * SGS) + (SG > 0 ? gl_SubgroupInvocationID : 0u), p.cout - 1);
      const uint i = (b * p.cout + co) * hw + s;
      const vec2 mine = load_pixels(p.dy, i);
      for (int j = 0; j < SGS; ++j) {
        g[k][j][0] = SG > 0 ? subgroupShuffle(mine.x, uint(j)) : mine.x;
        if (PAIRS != 0) g[k][j][PP - 1] = SG > 0 ? subgroupShuffle(mine.y, uint(j)) : mine.y;
      }
    }
    const uint xb = (b * p.cin + cic) * hw;
    for (int ky = 0; ky < K; ++ky) {
      const int yy = y + (ky - r) * p.dilation;
      if (yy < 0 || yy >= H) continue;
      for (int kx = 0; kx < K; ++kx) {
        const int xx = x + (kx - r) * p.dilation;
        if (xx < 0 || xx >= W) continue;  // with PAIRS, xx + 1 is in or out with xx
        const uint i = xb + uint(yy * W + xx);
        const vec2 v = load_pixels(p.x, i);
        for (int k = 0; k < NG; ++k)
          for (int j = 0; j < SGS; ++j) {
            float a = fma(v.x, g[k][j][0], acc[ky][kx][k][j]);
            if (PAIRS != 0) a = fma(v.y, g[k][j][PP - 1], a);
            acc[ky][kx][k][j] = a;
          }
      }
    }
  }

  if (ci >= p.cin) return;
  const uint kk = uint(K * K);
  const uint base = chunk * p.cout * p.cin * kk;
  for (int k = 0; k < NG; ++k)
    for (int j = 0; j < SGS; ++j)
      for (int ky = 0; ky < K; ++ky)
        for (int kx = 0; kx < K; ++kx) {
          const uint co = co0 + uint(k * SGS + j);
          if (co < p.cout) p.part.v[base + (co * p.cin + ci) * kk + uint(ky * K + kx)] = acc[ky][kx][k][j];
        }
}
