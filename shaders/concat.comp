#version 450
#extension GL_GOOGLE_include_directive : require
// Copies a block of `count` channels between NCHW tensors of the same N, H, W:
// dst[n, dst_c0 + c, :] (+)= src[n, src_c0 + c, :]. Forward of channel concat and its backward.
#include "common.glsl"

layout(push_constant) uniform Push {
  Floats src;
  Floats dst;
  uint n;
  uint count;
  uint hw;
  uint src_channels;
  uint src_c0;
  uint dst_channels;
  uint dst_c0;
  uint accumulate;
} p;

void main() {
  const uint i = kp_flat_index();
  if (i >= p.n * p.count * p.hw) return;
  const uint s = i % p.hw;
  const uint c = (i / p.hw) % p.count;
  const uint b = i / (p.hw * p.count);
  const float v = p.src.v[(b * p.src_channels + p.src_c0 + c) * p.hw + s];
  const uint o = (b * p.dst_channels + p.dst_c0 + c) * p.hw + s;
  p.dst.v[o] = p.accumulate != 0 ? p.dst.v[o] + v : v;
}
