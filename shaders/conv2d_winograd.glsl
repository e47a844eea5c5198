// Winograd F(4x4, 3x3) convolution (Lavin and Gray, 2015), stride 1, 'same' zero padding, any
// dilation; the same results as conv2d_direct.glsl up to fp32 rounding, with 4x fewer
// multiplies. A dilated convolution is an ordinary one on each of the d x d sub-grids of
// positions with the same residue modulo d, so a tile is 4 x 4 outputs spaced by d:
//   rows y0 + i*d, columns x0 + j*d (i, j < 4), reading the 6 x 6 inputs at offsets (a-1)*d.
// Per input channel: V = B^T x B (6 x 6), then for every one of the 36 positions t and each of
// the COB output channels acc[t][co] += U[ci][t][co] * V[t]; at the end Y = A^T acc A.
// U = G w G^T comes from conv2d_winograd_pack.comp, [Cin, 36, cout_pad] with the output
// channels innermost, so weights are read as in conv2d_direct.glsl (one lane per weight pair,
// shared by subgroupShuffle, SG > 0; vec4 loads otherwise).
// Slot s along a row has x0 = (s / d)*4*d + s % d (rows alike). The body of conv2d_winograd.comp
// and conv2d_winograd_wide.comp; same push constants and epilogue as the direct kernel.
// Launch: local (LX, 1, 1), LX a multiple of SG; groups (ceil(xslots/LX), yslots, N * cout_pad/COB)
// with xslots = d * ceil(W / (4d)), yslots = d * ceil(H / (4d)).
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#include "common.glsl"
#include "pairs.glsl"

layout(constant_id = 3) const int COB = 16;  // output channels per invocation, multiple of 4 (and of SG)
layout(constant_id = 4) const int SG = 0;    // cooperative weight loads over subgroups of this size; 0: off
layout(constant_id = 5) const int EPILOGUE = 0;
layout(constant_id = 6) const int WIDE_W = 0;  // SG > 0, COB/SG even: weight pairs (wide variant only)

#include "conv2d_common.glsl"

const int M = 4;      // outputs per tile side
const int A = M + 2;  // inputs per tile side
const int SGS = SG > 0 ? SG : 1;
const int G = SG > 0 ? (WIDE_W != 0 ? 2 * SGS : SGS) : 4;  // channels one weight load spreads over
const int NG = COB / G;

// The transforms of F(4x4, 3x3) with interpolation points 0, +-1, +-2 and infinity.
const float BT[A][A] = float[A][A](float[A](4, 0, -5, 0, 1, 0), float[A](0, -4, -4, 1, 1, 0),
                                   float[A](0, 4, -4, -1, 1, 0), float[A](0, -2, -1, 2, 1, 0),
                                   float[A](0, 2, -1, -2, 1, 0), float[A](0, 4, 0, -5, 0, 1));
const float AT[M][A] = float[M][A](float[A](1, 1, 1, 1, 1, 0), float[A](0, 1, -1, 2, -2, 0),
                                   float[A](0, 1, 1, 4, 4, 0), float[A](0, 1, -1, 8, -8, 1));

// Every register array is indexed by the induction variables of fully unrolled loops only (see
// conv2d_direct.glsl: a computed index keeps lavapipe's arrays in memory).
void main() {
  const int W = int(p.width), H = int(p.h), d = p.dilation;
  const int sx = int(gl_WorkGroupID.x * gl_WorkGroupSize.x + gl_LocalInvocationID.x);
  const int sy = int(gl_WorkGroupID.y);
  const int x0 = (sx / d) * M * d + sx % d;
  const int y0 = (sy / d) * M * d + sy % d;
  const uint co_groups = p.cout_pad / COB;
  const uint b = gl_WorkGroupID.z / co_groups;
  const uint co0 = (gl_WorkGroupID.z % co_groups) * COB;
  const uint hw = p.h * p.width;
  const uint lane = SG > 0 ? gl_SubgroupInvocationID : 0u;
  // Lanes past the last slot still run (their subgroup shares weight loads) but load nothing.
  const bool live = x0 < W && y0 < H;

  int row[A], col[A];
  bool row_ok[A], col_ok[A];
  for (int a = 0; a < A; ++a) {
    const int yy = y0 + (a - 1) * d, xx = x0 + (a - 1) * d;
    row_ok[a] = live && yy >= 0 && yy < H;
    col_ok[a] = xx >= 0 && xx < W;
    row[a] = row_ok[a] ? yy * W : 0;
    col[a] = col_ok[a] ? xx : 0;
  }

  float acc[A][A][NG][G];
  for (int a = 0; a < A; ++a)
    for (int c = 0; c < A; ++c)
      for (int k = 0; k < NG; ++k)
        for (int g = 0; g < G; ++g) acc[a][c][k][g] = 0.0;

  uint xi = b * p.cin * hw;
  uint wi = co0;  // float index of this channel's first weight for co0
  for (uint ci = 0; ci < p.cin; ++ci) {
    float v[A][A];
    for (int a = 0; a < A; ++a)
      for (int c = 0; c < A; ++c) v[a][c] = row_ok[a] && col_ok[c] ? p.x.v[xi + uint(row[a] + col[c])] : 0.0;
    // V = B^T v B, rows then columns; the zeros and ones of B fold away once unrolled.
    float u[A][A];
    for (int a = 0; a < A; ++a)
      for (int c = 0; c < A; ++c) {
        float s = 0.0;
        for (int e = 0; e < A; ++e) s += BT[a][e] * v[e][c];
        u[a][c] = s;
      }
    for (int a = 0; a < A; ++a)
      for (int c = 0; c < A; ++c) {
        float s = 0.0;
        for (int e = 0; e < A; ++e) s += u[a][e] * BT[c][e];
        v[a][c] = s;
      }
    for (int a = 0; a < A; ++a)
      for (int c = 0; c < A; ++c) {
        const uint wt = wi + uint(a * A + c) * p.cout_pad;
        for (int k = 0; k < NG; ++k) {
          const uint wk = wt + uint(k * G);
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
            acc[a][c][k][g] = fma(v[a][c], w, acc[a][c][k][g]);
          }
        }
      }
    wi += uint(A * A) * p.cout_pad;
    xi += hw;
  }

  if (!live) return;
  for (int k = 0; k < NG; ++k)
    for (int g = 0; g < G; ++g) {
      const uint co = co0 + uint(k * G + g);
      if (co >= p.cout) continue;
      const vec3 q = conv_channel(co);
      // Y = A^T acc A: columns first (4 x 6), then rows.
      float t[M][A];
      for (int i = 0; i < M; ++i)
        for (int c = 0; c < A; ++c) {
          float s = 0.0;
          for (int e = 0; e < A; ++e) s += AT[i][e] * acc[e][c][k][g];
          t[i][c] = s;
        }
      for (int i = 0; i < M; ++i) {
        const int yy = y0 + i * d;
        if (yy >= H) continue;
        for (int j = 0; j < M; ++j) {
          const int xx = x0 + j * d;
          if (xx >= W) continue;
          float s = 0.0;
          for (int e = 0; e < A; ++e) s += t[i][e] * AT[j][e];
          conv_write(conv_out_index(b, co, yy, xx), conv_finish(s, q));
        }
      }
    }
}
