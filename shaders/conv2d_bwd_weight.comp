#version 450
#extension GL_GOOGLE_include_directive : require
// The convolution weight gradient with 32-bit loads only (shaders/conv2d_bwd_weight.glsl).
#include "conv2d_bwd_weight.glsl"
