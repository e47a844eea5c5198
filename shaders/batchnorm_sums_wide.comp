#version 450
#extension GL_GOOGLE_include_directive : require
// Batch norm's per-plane sums (shaders/batchnorm_sums.glsl) with 64-bit paired loads, for
// devices with shaderInt64.
#define KP_WIDE_LOADS 1
#include "batchnorm_sums.glsl"
