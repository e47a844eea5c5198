#version 450
#extension GL_GOOGLE_include_directive : require
// Copies an h x w window of every (n, c) plane between NCHW tensors of the same N and C:
// dst[n, c, dst_top + y, dst_left + x] (+)= src[n, c, src_top + y, src_left + x]. A spatial crop
// and its backward (the finder's search computes each layer on the window the next one reads).
#include "common.glsl"

layout(push_constant) uniform Push {
  Floats src;
  Floats dst;
  uint planes;  // N * C
  uint h;
  uint w;
  uint src_h;
  uint src_w;
  uint src_top;
  uint src_left;
  uint dst_h;
  uint dst_w;
  uint dst_top;
  uint dst_left;
  uint accumulate;
} p;

void main() {
  const uint i = kp_flat_index();
  if (i >= p.planes * p.h * p.w) return;
  const uint x = i % p.w;
  const uint y = (i / p.w) % p.h;
  const uint plane = i / (p.w * p.h);
  const float v = p.src.v[(plane * p.src_h + p.src_top + y) * p.src_w + p.src_left + x];
  const uint o = (plane * p.dst_h + p.dst_top + y) * p.dst_w + p.dst_left + x;
  p.dst.v[o] = p.accumulate != 0 ? p.dst.v[o] + v : v;
}
