// Direct 2-D convolution, stride 1, 'same' zero padding, any dilation:
//   y[n, co, y, x] (+)= bias[co] + sum_{ci, ky, kx} w[co, ci, ky, kx] * x[n, ci, y + (ky-r)d, x + (kx-r)d]
// with r = K/2, weights pre-packed by conv2d_pack.comp as [Cin, K*K, cout_pad].
// The body of conv2d.comp and conv2d_wide.comp; the wide variant reads two adjacent floats with
// one 64-bit load (shaders/pairs.glsl).
//
// Register blocking: each invocation owns PB rows x NX adjacent columns (NX = 1 or 2) for COB
// output channels, so each loaded input feeds COB FMAs. Bounds checks are hoisted out of the
// channel loop. Weights are read one of two ways (constant SG):
//   SG = 0: every invocation reads the same vec4s (uniform loads: broadcast by GPU caches);
//   SG > 0: the SG lanes of a subgroup each read consecutive weights and pass them around with
//           subgroupShuffle. On CPU devices (lavapipe), where every load is a per-lane loop and
//           shuffles are register moves, this cuts weight loads SG-fold.
// Pairs: one 64-bit load brings two weights (SG > 0, COB/SG even) or the inputs of both columns
// of a tap (NX = 2, W even and the tap's column offset even, so the pair is 8-byte aligned); one
// 64-bit store writes both columns' outputs (NX = 2, W even).
// Epilogue: bias, scale and shift are loaded once per output channel and shared over the
// subgroup, not loaded per output (that cost more than a third of a fused layer on lavapipe).
// Launch: local (LX, 1, 1), LX a multiple of SG; groups (ceil(W/(LX*NX)), ceil(H/PB), N * cout_pad/COB).
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#include "common.glsl"
#include "pairs.glsl"

layout(constant_id = 3) const int K = 3;
layout(constant_id = 4) const int COB = 16;  // output channels per invocation, multiple of 4 (and of SG)
layout(constant_id = 5) const int PB = 4;    // output rows per invocation
layout(constant_id = 6) const int SG = 0;    // cooperative weight loads over subgroups of this size; 0: off
// Epilogue (inference): 0 none; 1: y = leaky(acc * scale[co] + shift[co]) — batch norm folded in
// and its activation fused, so a trunk layer is one dispatch.
layout(constant_id = 7) const int EPILOGUE = 0;
layout(constant_id = 8) const int NX = 1;    // adjacent output columns per invocation, 1 or 2
// 64-bit paired loads (wide variant only; the host checks alignment and parity). Constants, not
// runtime flags: lavapipe runs both sides of a branch it cannot prove uniform.
layout(constant_id = 9) const int WIDE_X = 0;   // NX = 2, W even, every tap's column offset even
layout(constant_id = 10) const int WIDE_W = 0;  // SG > 0, COB/SG even
layout(constant_id = 11) const int WIDE_Y = 0;  // NX = 2, W even: both columns' outputs in one store

#include "conv2d_common.glsl"

const int SGS = SG > 0 ? SG : 1;
// Output channels come in NG groups of G: the channels one weight load spreads over the subgroup
// (2*SG with weight pairs, SG with single loads) or one vec4 (SG = 0).
const int G = SG > 0 ? (WIDE_W != 0 ? 2 * SGS : SGS) : 4;
const int NG = COB / G;

// Every register array below is indexed by the induction variables of loops whose trip counts
// equal the array's dimensions: that is what makes Mesa's NIR unroll them fully (its
// array-access heuristic). An index such as k*G + j is not, and a loop that stays rolled indexes
// its arrays dynamically: 5-10x slower on lavapipe (BENCHMARKS.md).
void main() {
  const int W = int(p.width), H = int(p.h);
  const int x = int(gl_WorkGroupID.x * gl_WorkGroupSize.x + gl_LocalInvocationID.x) * NX;
  const int y0 = int(gl_WorkGroupID.y) * PB;
  const uint co_groups = p.cout_pad / COB;
  const uint b = gl_WorkGroupID.z / co_groups;
  const uint co0 = (gl_WorkGroupID.z % co_groups) * COB;
  const uint hw = p.h * p.width;
  const uint x_base = b * p.cin * hw;
  const int r = K / 2;
  const uint lane = SG > 0 ? gl_SubgroupInvocationID : 0u;

  float acc[PB][NX][NG][G];
  for (int i = 0; i < PB; ++i)
    for (int c = 0; c < NX; ++c)
      for (int k = 0; k < NG; ++k)
        for (int g = 0; g < G; ++g) acc[i][c][k][g] = 0.0;

  for (int ky = 0; ky < K; ++ky) {
    for (int kx = 0; kx < K; ++kx) {
      uint off[PB][NX];
      bool ok[PB][NX];
      for (int i = 0; i < PB; ++i) {
        const int yy = y0 + i + (ky - r) * p.dilation;
        for (int c = 0; c < NX; ++c) {
          const int xx = x + c + (kx - r) * p.dilation;
          ok[i][c] = xx >= 0 && xx < W && yy >= 0 && yy < H;
          off[i][c] = ok[i][c] ? uint(yy * W + xx) : 0u;
        }
      }
      uint wi = uint(ky * K + kx) * p.cout_pad + co0;  // float index of this tap's first weight
      uint xi = x_base;
      for (uint ci = 0; ci < p.cin; ++ci) {
        float v[PB][NX];
        if (WIDE_X != 0 && NX == 2) {  // both columns of a pair are in or out together
          for (int i = 0; i < PB; ++i) {
            const vec2 t = ok[i][0] ? load_pair(p.x, xi + off[i][0]) : vec2(0.0);
            v[i][0] = t.x;
            v[i][NX - 1] = t.y;
          }
        } else {
          for (int i = 0; i < PB; ++i)
            for (int c = 0; c < NX; ++c) v[i][c] = ok[i][c] ? p.x.v[xi + off[i][c]] : 0.0;
        }
        for (int k = 0; k < NG; ++k) {
          const uint wk = wi + uint(k * G);
          // This lane's share of the group: channels 2*lane and 2*lane + 1 (weight pairs), lane
          // (single loads), or all four (vec4, the same for every invocation).
          vec2 mine = vec2(0.0);
          vec4 wv = vec4(0.0);
          if (SG > 0 && WIDE_W != 0) mine = load_pair(p.w1, wk + 2u * lane);
          else if (SG > 0) mine.x = p.w1.v[wk + lane];
          else wv = p.w4.v[wk / 4u];
          for (int g = 0; g < G; ++g) {
            float w;
            if (SG > 0 && WIDE_W != 0) w = subgroupShuffle((g & 1) == 0 ? mine.x : mine.y, uint(g >> 1));
            else if (SG > 0) w = subgroupShuffle(mine.x, uint(g));
            else w = wv[g];
            for (int i = 0; i < PB; ++i)
              for (int c = 0; c < NX; ++c) acc[i][c][k][g] = fma(v[i][c], w, acc[i][c][k][g]);
          }
        }
        wi += uint(K * K) * p.cout_pad;
        xi += hw;
      }
    }
  }

  for (int k = 0; k < NG; ++k) {
    // The group's epilogue parameters, loaded once per channel: lane l loads channel
    // k*G + h*SG + l and the subgroup shares them (SG = 0: one channel per h).
    vec3 q[G / SGS][SGS];
    for (int h = 0; h < G / SGS; ++h) {
      const vec3 mine = conv_channel(min(co0 + uint(k * G + h * SGS) + lane, p.cout - 1u));
      for (int s = 0; s < SGS; ++s)
        q[h][s] = SG > 0 ? vec3(subgroupShuffle(mine.x, uint(s)), subgroupShuffle(mine.y, uint(s)),
                                subgroupShuffle(mine.z, uint(s)))
                         : mine;
    }
    for (int g = 0; g < G; ++g) {
      const uint co = co0 + uint(k * G + g);
      for (int i = 0; i < PB; ++i) {
        const int yy = y0 + i;
        if (co >= p.cout || yy >= H || x >= W) continue;
        const vec3 qq = q[g / SGS][g % SGS];
        const uint o = conv_out_index(b, co, yy, x);
        if (WIDE_Y != 0 && NX == 2) {  // x even and W even: x + 1 < W too
          vec2 v = vec2(conv_finish(acc[i][0][k][g], qq), conv_finish(acc[i][NX - 1][k][g], qq));
          if (p.accumulate != 0) v += load_pair(p.y, o);
          store_pair(p.y, o, v);
        } else {
          for (int c = 0; c < NX; ++c)
            if (x + c < W) conv_write(o + uint(c), conv_finish(acc[i][c][k][g], qq));
        }
      }
    }
  }
}
