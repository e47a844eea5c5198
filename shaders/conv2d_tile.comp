#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_EXT_control_flow_attributes : require
// Direct 2-D convolution like conv2d_direct.glsl (same push constants, packed weights and
// epilogue), with another register tile: each invocation owns PB x PX outputs spaced by the dilation,
//   rows y0 + i*d (i < PB), columns x0 + j*d (j < PX),
// for COB output channels. The taps of neighbouring outputs then land on the same inputs, so one
// input channel needs (PB+2)(PX+2) loads for all 9 taps instead of 9*PB. Output positions are
// grouped by their residue modulo d: slot s along a row has x0 = (s / d)*PX*d + s % d (rows
// alike). On lavapipe (Mesa 22.3) this is slower than the direct kernel: tiles past 2x2 x 8
// channels fall off a cliff in its compiler (BENCHMARKS.md), so the autotuner offers it on GPUs
// only.
// Launch: local (LX, 1, 1); groups (ceil(xslots/LX), yslots, N * cout_pad/COB) with
// xslots = d * ceil(W / (PX*d)), yslots = d * ceil(H / (PB*d)).
#include "common.glsl"

layout(constant_id = 3) const int K = 3;
layout(constant_id = 4) const int COB = 16;  // output channels per invocation, multiple of 4 (and of SG)
layout(constant_id = 5) const int PB = 4;    // output rows per invocation
layout(constant_id = 6) const int SG = 0;    // subgroup-shared weight loads (see conv2d_direct.glsl); 0: off
layout(constant_id = 7) const int EPILOGUE = 0;
layout(constant_id = 8) const int PX = 2;    // output columns per invocation

#include "conv2d_common.glsl"

const int SGS = SG > 0 ? SG : 1;
const int R = K / 2;
const int NR = PB + 2 * R;  // input rows one channel needs
const int NC = PX + 2 * R;  // input columns

void main() {
  const int W = int(p.width), H = int(p.h), d = p.dilation;
  const int sx = int(gl_WorkGroupID.x * gl_WorkGroupSize.x + gl_LocalInvocationID.x);
  const int sy = int(gl_WorkGroupID.y);
  const int x0 = (sx / d) * PX * d + sx % d;
  const int y0 = (sy / d) * PB * d + sy % d;
  const uint co_groups = p.cout_pad / COB;
  const uint b = gl_WorkGroupID.z / co_groups;
  const uint co0 = (gl_WorkGroupID.z % co_groups) * COB;
  const uint hw = p.h * p.width;
  const uint lane = SG > 0 ? gl_SubgroupInvocationID : 0u;
  // Lanes past the last slot still run (their subgroup shares weight loads) but load nothing.
  const bool live = x0 < W;

  int row[NR];
  bool row_ok[NR];
  for (int a = 0; a < NR; ++a) {
    const int yy = y0 + (a - R) * d;
    row_ok[a] = live && yy >= 0 && yy < H;
    row[a] = row_ok[a] ? yy * W : 0;
  }
  int col[NC];
  bool col_ok[NC];
  for (int c = 0; c < NC; ++c) {
    const int xx = x0 + (c - R) * d;
    col_ok[c] = xx >= 0 && xx < W;
    col[c] = col_ok[c] ? xx : 0;
  }

  float acc[PB * PX][COB];
  for (int i = 0; i < PB * PX; ++i)
    for (int j = 0; j < COB; ++j) acc[i][j] = 0.0;

  uint xi = b * p.cin * hw;
  uint wi = co0;  // float index of this channel's first tap weight for co0
  for (uint ci = 0; ci < p.cin; ++ci) {
    // All (PB+2R) x (PX+2R) inputs of one channel, then all K*K taps on them. Every loop below is
    // unrolled, so that v and acc stay in registers.
    float v[NR][NC];
    [[unroll]] for (int a = 0; a < NR; ++a)
      [[unroll]] for (int c = 0; c < NC; ++c) v[a][c] = row_ok[a] && col_ok[c] ? p.x.v[xi + uint(row[a] + col[c])] : 0.0;
    [[unroll]] for (int ky = 0; ky < K; ++ky) {
      [[unroll]] for (int kx = 0; kx < K; ++kx) {
        const uint tap = wi + uint(ky * K + kx) * p.cout_pad;
        if (SG > 0) {
          [[unroll]] for (int k = 0; k < COB / SGS; ++k) {
            const float mine = p.w1.v[tap + uint(k * SGS) + lane];
            [[unroll]] for (int j = 0; j < SGS; ++j) {
              const float wv = subgroupShuffle(mine, uint(j));
              [[unroll]] for (int i = 0; i < PB; ++i)
                [[unroll]] for (int c = 0; c < PX; ++c)
                  acc[i * PX + c][k * SGS + j] = fma(v[i + ky][c + kx], wv, acc[i * PX + c][k * SGS + j]);
            }
          }
        } else {
          [[unroll]] for (int j = 0; j < COB / 4; ++j) {
            const vec4 wv = p.w4.v[tap / 4u + uint(j)];
            [[unroll]] for (int i = 0; i < PB; ++i) {
              [[unroll]] for (int c = 0; c < PX; ++c) {
                const float u = v[i + ky][c + kx];
                const int o = i * PX + c;
                acc[o][4 * j] = fma(u, wv.x, acc[o][4 * j]);
                acc[o][4 * j + 1] = fma(u, wv.y, acc[o][4 * j + 1]);
                acc[o][4 * j + 2] = fma(u, wv.z, acc[o][4 * j + 2]);
                acc[o][4 * j + 3] = fma(u, wv.w, acc[o][4 * j + 3]);
              }
            }
          }
        }
      }
    }
    wi += uint(K * K) * p.cout_pad;
    xi += hw;
  }

  if (!live) return;
  for (int i = 0; i < PB; ++i) {
    const int yy = y0 + i * d;
    if (yy >= H) break;
    for (int c = 0; c < PX; ++c) {
      const int xx = x0 + c * d;
      if (xx >= W) break;
      for (int j = 0; j < COB; ++j) {
        const uint co = co0 + uint(j);
        if (co >= p.cout) break;
        conv_store(b, co, yy, xx, acc[i * PX + c][j]);
      }
    }
  }
}
