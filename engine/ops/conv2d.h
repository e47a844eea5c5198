// 2-D convolution, stride 1, 'same' zero padding, any dilation, K = 3 or 1 (1x1), optional bias
// (shaders/conv2d*.comp). x [N, Cin, H, W], w [Cout, Cin, K, K], bias [Cout], y [N, Cout, H, W].
// Backward data runs the forward kernel on flipped, transposed weights; backward weight sums
// per-chunk partial products.
#pragma once

#include "engine/ops/launch.h"

namespace kp::ops {

// Register blocking of the forward kernel: cob output channels x pb rows per invocation, lx
// invocations along a row per workgroup; sg > 0 shares weight loads across subgroups of sg lanes
// (see shaders/conv2d_direct.glsl); nx adjacent columns per invocation, whose inputs come in
// pairs through 64-bit loads on devices with shaderInt64. px > 0 selects the tile kernel
// (shaders/conv2d_tile.comp): pb rows x px columns spaced by the dilation, which shares input
// loads between taps. Zeros mean "the device's default" (conv2d_defaults).
struct ConvForwardConfig {
  int cob = 0;
  int pb = 0;
  int lx = 0;
  int sg = -1;
  int px = 0;
  int nx = 0;  // adjacent output columns per invocation of the direct kernel, 1 or 2 (0: default)
  // 4: Winograd F(4x4, 3x3) (shaders/conv2d_winograd.glsl, 3x3 kernels only; cob, sg and lx
  // apply, pb, px and nx do not); 0: the direct or tile kernel.
  int wino = 0;
};
// Of the weight-gradient kernel: cob output channels per invocation (all K*K taps), sg as above.
struct ConvWeightConfig {
  int cob = 0;
  int sg = -1;
};

// Whether the kernels share loads across subgroups on this device: CPU devices (lavapipe), where
// loads are expensive and shuffles cheap.
bool conv2d_uses_subgroups(const DeviceInfo& device);

// The variants chosen for a device: subgroup-shared loads where loads are expensive and shuffles
// cheap (CPU devices), uniform loads elsewhere. Fields already set in `requested` are kept.
ConvForwardConfig conv2d_defaults(const DeviceInfo& device, ConvForwardConfig requested = {});
ConvWeightConfig conv2d_defaults(const DeviceInfo& device, ConvWeightConfig requested = {});

// Inference epilogue fused into the forward: y = leaky(conv * scale[co] + shift[co], slope), a
// folded batch norm and its activation (see batch_norm_fold).
struct ConvEpilogue {
  Tensor scale, shift;  // [Cout]
  float slope = 0.1f;
};

Tensor conv2d(const Tensor& x, const Tensor& w, const Tensor& bias, int dilation);
void conv2d_forward(const Tensor& x, const Tensor& w, const Tensor& bias, int dilation, const Out& y,
                    const ConvForwardConfig& config = {});
// Forward with the epilogue; y must not accumulate.
Tensor conv2d_fused(const Tensor& x, const Tensor& w, const Tensor& bias, int dilation, const ConvEpilogue& epilogue,
                    const ConvForwardConfig& config = {});
void conv2d_backward_data(const Tensor& dy, const Tensor& w, int dilation, const Out& dx,
                          const ConvForwardConfig& config = {});
void conv2d_backward_weight(const Tensor& x, const Tensor& dy, int dilation, const Out& dw,
                            const ConvWeightConfig& config = {});
void conv2d_backward_bias(const Tensor& dy, const Out& db);

// FLOP of one forward (2 per multiply-add); backward data and weight cost the same.
double conv2d_flops(const Shape& x, const Shape& w);

}  // namespace kp::ops
