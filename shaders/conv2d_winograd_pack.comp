#version 450
#extension GL_GOOGLE_include_directive : require
// The weights of the Winograd F(4x4, 3x3) kernel (conv2d_winograd.glsl): for every pair of
// packed input channel c and output channel o, U = G g G^T (6 x 6) of its 3x3 taps g, stored as
// U [Cin, 36, out_pad] with the output channels innermost and zeros in the padding.
// TRANSPOSE (backward data): the packed convolution maps Cout -> Cin with the taps flipped, as in
// conv2d_pack.comp. One invocation per (c, o).
#include "common.glsl"

layout(constant_id = 3) const bool TRANSPOSE = false;

layout(push_constant) uniform Push {
  Floats w;       // [Cout, Cin, 3, 3]
  Floats packed;  // [in_ch, 36, out_pad]
  uint cout;
  uint cin;
  uint out_pad;
} p;

const float GM[6][3] = float[6][3](float[3](0.25, 0, 0), float[3](-1.0 / 6, -1.0 / 6, -1.0 / 6),
                                   float[3](-1.0 / 6, 1.0 / 6, -1.0 / 6), float[3](1.0 / 24, 1.0 / 12, 1.0 / 6),
                                   float[3](1.0 / 24, -1.0 / 12, 1.0 / 6), float[3](0, 0, 1));

void main() {
  const uint i = kp_flat_index();
  const uint in_ch = TRANSPOSE ? p.cout : p.cin;   // input channels of the packed conv
  const uint out_ch = TRANSPOSE ? p.cin : p.cout;  // its output channels
  if (i >= in_ch * p.out_pad) return;
  const uint o = i % p.out_pad;
  const uint c = i / p.out_pad;
  float g[3][3];
  for (int a = 0; a < 3; ++a)
    for (int e = 0; e < 3; ++e) {
      float v = 0.0;
      if (o < out_ch) {
        if (TRANSPOSE) v = p.w.v[(c * p.cin + o) * 9u + uint(8 - (a * 3 + e))];
        else v = p.w.v[(o * p.cin + c) * 9u + uint(a * 3 + e)];
      }
      g[a][e] = v;
    }
  float t[6][3];  // G g
  for (int a = 0; a < 6; ++a)
    for (int e = 0; e < 3; ++e) t[a][e] = GM[a][0] * g[0][e] + GM[a][1] * g[1][e] + GM[a][2] * g[2][e];
  const uint base = c * 36u * p.out_pad + o;
  for (int a = 0; a < 6; ++a)
    for (int e = 0; e < 6; ++e)
      p.packed.v[base + uint(a * 6 + e) * p.out_pad] = t[a][0] * GM[e][0] + t[a][1] * GM[e][1] + t[a][2] * GM[e][2];
}
