#version 450
#extension GL_GOOGLE_include_directive : require
// Batch norm, per-channel parts (one invocation per channel). M = elements per channel.
// MODE 0 mean:       mean = sum/M
// MODE 1 finalize:   var = sqsum/M (biased, used to normalize); invstd = 1/sqrt(var + eps);
//                    running_mean = mom*running_mean + (1-mom)*mean;
//                    running_var  = mom*running_var  + (1-mom)*var*M/(M-1)   (unbiased)
// MODE 2 eval:       mean = running_mean; invstd = 1/sqrt(running_var + eps)
// MODE 3 grads:      dgamma (+)= invstd * sum_dy_xc;  dbeta (+)= sum_dy   (from sums [2, C])
// MODE 5 merge:      from per-plane moments [N, 2, C] (batchnorm_sums MODE 4: mean, squared
//                    deviations of hw = M/N elements each): mean = the planes' mean, sqsum =
//                    sum M2 + hw * sum (mean_n - mean)^2 (Chan et al.); then as finalize
// MODE 4 fold:       the inference map as y = x * scale + shift: scale = gamma / sqrt(running_var +
//                    eps) (into invstd), shift = beta - running_mean * scale (into mean)
#include "common.glsl"

layout(constant_id = 3) const int MODE = 0;

layout(push_constant) uniform Push {
  Floats sums;   // MODE 0: sum [C]; MODE 1: sqsum [C]; MODE 3: [2, C]
  Floats mean;
  Floats invstd;
  Floats running_mean;
  Floats running_var;
  Floats dgamma;  // MODE 3, may be the same as dbeta when there is no gamma (then unused)
  Floats dbeta;
  uint channels;
  float count;    // M
  float eps;
  float momentum;
  uint update_running;
  uint has_gamma;
  uint accumulate;        // into dbeta
  uint accumulate_gamma;  // into dgamma
  uint planes;            // MODE 5: N
} p;

// var = sqsum/M; the running statistics follow.
void finalize(uint c, float sqsum) {
  const float var = sqsum / p.count;
  p.invstd.v[c] = inversesqrt(var + p.eps);
  if (p.update_running != 0) {
    const float unbiased = p.count > 1.0 ? var * p.count / (p.count - 1.0) : var;
    p.running_mean.v[c] = p.momentum * p.running_mean.v[c] + (1.0 - p.momentum) * p.mean.v[c];
    p.running_var.v[c] = p.momentum * p.running_var.v[c] + (1.0 - p.momentum) * unbiased;
  }
}

void main() {
  const uint c = kp_flat_index();
  if (c >= p.channels) return;
  if (MODE == 0) {
    p.mean.v[c] = p.sums.v[c] / p.count;
  } else if (MODE == 1) {
    finalize(c, p.sums.v[c]);
  } else if (MODE == 5) {
    const uint C = p.channels;
    float mean = 0.0;
    for (uint n = 0; n < p.planes; ++n) mean += p.sums.v[2u * n * C + c];
    mean /= float(p.planes);
    float m2 = 0.0, between = 0.0;
    for (uint n = 0; n < p.planes; ++n) {
      const float d = p.sums.v[2u * n * C + c] - mean;
      m2 += p.sums.v[(2u * n + 1u) * C + c];
      between += d * d;
    }
    p.mean.v[c] = mean;
    finalize(c, m2 + between * (p.count / float(p.planes)));
  } else if (MODE == 2) {
    p.mean.v[c] = p.running_mean.v[c];
    p.invstd.v[c] = inversesqrt(p.running_var.v[c] + p.eps);
  } else if (MODE == 4) {
    const float scale = (p.has_gamma != 0 ? p.dgamma.v[c] : 1.0) * inversesqrt(p.running_var.v[c] + p.eps);
    p.invstd.v[c] = scale;
    p.mean.v[c] = p.dbeta.v[c] - p.running_mean.v[c] * scale;
  } else {
    const float db = p.sums.v[c];
    p.dbeta.v[c] = p.accumulate != 0 ? p.dbeta.v[c] + db : db;
    if (p.has_gamma != 0) {
      const float dg = p.invstd.v[c] * p.sums.v[p.channels + c];
      p.dgamma.v[c] = p.accumulate_gamma != 0 ? p.dgamma.v[c] + dg : dg;
    }
  }
}
