#version 450
#extension GL_GOOGLE_include_directive : require
// Batch norm's per-plane sums (shaders/batchnorm_sums.glsl) with two 32-bit loads per pair.
#include "batchnorm_sums.glsl"
