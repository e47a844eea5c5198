#version 450
#extension GL_GOOGLE_include_directive : require
// The direct convolution with 32-bit loads only (shaders/conv2d_direct.glsl), for devices
// without shaderInt64.
#include "conv2d_direct.glsl"
