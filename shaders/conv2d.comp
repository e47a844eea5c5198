#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
// Direct 2-D convolution, stride 1, 'same' zero padding, any dilation:
//   y[n, co, y, x] (+)= bias[co] + sum_{ci, ky, kx} w[co, ci, ky, kx] * x[n, ci, y + (ky-r)d, x + (kx-r)d]
// with r = K/2, weights pre-packed by conv2d_pack.comp as [Cin, K*K, cout_pad].
//
// Register blocking: each invocation owns PB rows of one output column for COB output channels,
// so each loaded input feeds COB FMAs. Bounds checks are hoisted out of the channel loop.
// Weights are read one of two ways (constant SG):
//   SG = 0: every invocation reads the same vec4s (uniform loads: broadcast by GPU caches);
//   SG > 0: the SG lanes of a subgroup each read one of SG consecutive weights and pass them
//           around with subgroupShuffle. On CPU devices (lavapipe), where every load is a
//           per-lane loop and shuffles are register moves, this cuts weight loads SG-fold.
// Launch: local (LX, 1, 1), LX a multiple of SG; groups (ceil(W/LX), ceil(H/PB), N * cout_pad/COB).
#include "common.glsl"

layout(constant_id = 3) const int K = 3;
layout(constant_id = 4) const int COB = 16;  // output channels per invocation, multiple of 4 (and of SG)
layout(constant_id = 5) const int PB = 4;    // output rows per invocation
layout(constant_id = 6) const int SG = 0;    // cooperative weight loads over subgroups of this size; 0: off
// Epilogue (inference): 0 none; 1: y = leaky(acc * scale[co] + shift[co]) — batch norm folded in
// and its activation fused, so a trunk layer is one dispatch.
layout(constant_id = 7) const int EPILOGUE = 0;

#include "conv2d_common.glsl"

const int SGS = SG > 0 ? SG : 1;

void main() {
  const int W = int(p.width), H = int(p.h);
  const int x = int(gl_WorkGroupID.x * gl_WorkGroupSize.x + gl_LocalInvocationID.x);
  const int y0 = int(gl_WorkGroupID.y) * PB;
  const uint co_groups = p.cout_pad / COB;
  const uint b = gl_WorkGroupID.z / co_groups;
  const uint co0 = (gl_WorkGroupID.z % co_groups) * COB;
  const bool x_in = x < W;
  const uint hw = p.h * p.width;
  const uint x_base = b * p.cin * hw;
  const int r = K / 2;
  const uint lane = SG > 0 ? gl_SubgroupInvocationID : 0u;

  float acc[PB][COB];
  for (int i = 0; i < PB; ++i)
    for (int j = 0; j < COB; ++j) acc[i][j] = 0.0;

  for (int ky = 0; ky < K; ++ky) {
    for (int kx = 0; kx < K; ++kx) {
      const int xx = x + (kx - r) * p.dilation;
      const bool ok_x = x_in && xx >= 0 && xx < W;
      uint off[PB];
      bool ok[PB];
      for (int i = 0; i < PB; ++i) {
        const int yy = y0 + i + (ky - r) * p.dilation;
        ok[i] = ok_x && yy >= 0 && yy < H;
        off[i] = ok[i] ? uint(yy * W + xx) : 0u;
      }
      uint wi = uint(ky * K + kx) * p.cout_pad + co0;  // float index of this tap's first weight
      uint xi = x_base;
      for (uint ci = 0; ci < p.cin; ++ci) {
        float v[PB];
        for (int i = 0; i < PB; ++i) v[i] = ok[i] ? p.x.v[xi + off[i]] : 0.0;
        if (SG > 0) {
          for (int k = 0; k < COB / SGS; ++k) {
            const float mine = p.w1.v[wi + uint(k * SGS) + lane];
            for (int j = 0; j < SGS; ++j) {
              const float wv = subgroupShuffle(mine, uint(j));
              for (int i = 0; i < PB; ++i) acc[i][k * SGS + j] = fma(v[i], wv, acc[i][k * SGS + j]);
            }
          }
        } else {
          for (int j = 0; j < COB / 4; ++j) {
            const vec4 wv = p.w4.v[wi / 4u + uint(j)];
            for (int i = 0; i < PB; ++i) {
              acc[i][4 * j] = fma(v[i], wv.x, acc[i][4 * j]);
              acc[i][4 * j + 1] = fma(v[i], wv.y, acc[i][4 * j + 1]);
              acc[i][4 * j + 2] = fma(v[i], wv.z, acc[i][4 * j + 2]);
              acc[i][4 * j + 3] = fma(v[i], wv.w, acc[i][4 * j + 3]);
            }
          }
        }
        wi += uint(K * K) * p.cout_pad;
        xi += hw;
      }
    }
  }

  if (!x_in) return;
  for (int i = 0; i < PB; ++i) {
    const int yy = y0 + i;
    if (yy >= H) break;
    for (int j = 0; j < COB; ++j) {
      const uint co = co0 + uint(j);
      if (co >= p.cout) break;
      conv_store(b, co, yy, x, acc[i][j]);
    }
  }
}
