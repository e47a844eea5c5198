#version 450
#extension GL_GOOGLE_include_directive : require
// The convolution weight gradient with 64-bit paired loads (shaders/conv2d_bwd_weight.glsl), for
// devices with shaderInt64.
#define KP_WIDE_LOADS 1
#include "conv2d_bwd_weight.glsl"
