#version 450
#extension GL_GOOGLE_include_directive : require
// Adam for every parameter of a step in two dispatches instead of two or three per tensor (the
// 48-channel model has 32 parameters). A table describes the tensors; per tensor t, with
// g' = g + 2 wd w (the loss term wd * sum w^2):
// MODE 0 norms:  one workgroup per tensor: norms[t] = ||g'||^2
// MODE 1 update: one workgroup per block of 256 elements (blocks[b] = its tensor):
//   g'' = g' * min(1, clip / ||g'||) (clip > 0); m = b1 m + (1-b1) g''; v = b2 v + (1-b2) g''^2;
//   w -= lr_t * m / (sqrt(v) + eps), lr_t = lr * sqrt(1 - b2^t) / (1 - b1^t) from the host.
// The gradient itself is left as it is.
#include "common.glsl"
#include "reduce_common.glsl"

layout(constant_id = 3) const int MODE = 0;

struct Entry {
  Floats w;
  Floats g;
  Floats m;
  Floats v;
  uint n;
  uint first_block;  // MODE 1: the tensor's first block
  float wd;
  uint pad;
};
layout(buffer_reference, std430, buffer_reference_align = 8) buffer Entries { Entry e[]; };

layout(push_constant) uniform Push {
  Entries table;
  Ints blocks;
  Floats norms;
  uint tensors;
  uint block_count;
  float lr_t;
  float beta1;
  float beta2;
  float eps;
  float clip;
} p;

void main() {
  const uint b = kp_flat_group();
  if (MODE == 0) {
    if (b >= p.tensors) return;  // uniform over the workgroup
    Entry t = p.table.e[b];
    float s = 0.0;
    for (uint i = gl_LocalInvocationID.x; i < t.n; i += gl_WorkGroupSize.x) {
      const float g = t.g.v[i] + 2.0 * t.wd * t.w.v[i];
      s += g * g;
    }
    const float total = kp_workgroup_sum(s);
    if (gl_LocalInvocationID.x == 0) p.norms.v[b] = total;
    return;
  }
  if (b >= p.block_count) return;
  const uint ti = uint(p.blocks.v[b]);
  Entry t = p.table.e[ti];
  const uint i = (b - t.first_block) * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
  if (i >= t.n) return;
  const float w = t.w.v[i];
  float g = t.g.v[i] + 2.0 * t.wd * w;
  if (p.clip > 0.0) {
    const float norm = sqrt(p.norms.v[ti]);
    if (norm > p.clip) g *= p.clip / norm;
  }
  const float m = p.beta1 * t.m.v[i] + (1.0 - p.beta1) * g;
  const float v = p.beta2 * t.v.v[i] + (1.0 - p.beta2) * g * g;
  t.m.v[i] = m;
  t.v.v[i] = v;
  t.w.v[i] = w - p.lr_t * m / (sqrt(v) + p.eps);
}
