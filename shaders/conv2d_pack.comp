#version 450
#extension GL_GOOGLE_include_directive : require
// Repacks conv weights w [Cout, Cin, K, K] for the forward kernels (conv2d_direct.glsl,
// conv2d_tile.comp): packed [Cin, K*K, CoutPad] with the output channels innermost (read as
// vec4) and zeros in the padding, so a kernel's COB output channels are contiguous.
// TRANSPOSE (backward data): packed [Cout, K*K, CinPad] with the taps flipped, which turns the
// data gradient into a forward convolution of dL/dy.
#include "common.glsl"

layout(constant_id = 3) const bool TRANSPOSE = false;

layout(push_constant) uniform Push {
  Floats w;
  Floats packed;
  uint cout;
  uint cin;
  uint kk;        // K*K
  uint out_pad;   // padded count of the packed "output" channels
} p;

void main() {
  const uint i = kp_flat_index();
  const uint in_ch = TRANSPOSE ? p.cout : p.cin;   // input channels of the packed conv
  const uint out_ch = TRANSPOSE ? p.cin : p.cout;  // its output channels
  if (i >= in_ch * p.kk * p.out_pad) return;
  const uint o = i % p.out_pad;
  const uint t = (i / p.out_pad) % p.kk;
  const uint c = i / (p.out_pad * p.kk);
  float v = 0.0;
  if (o < out_ch) {
    if (TRANSPOSE) v = p.w.v[(c * p.cin + o) * p.kk + (p.kk - 1u - t)];
    else v = p.w.v[(o * p.cin + c) * p.kk + t];
  }
  p.packed.v[i] = v;
}
