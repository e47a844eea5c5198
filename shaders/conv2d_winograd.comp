#version 450
#extension GL_GOOGLE_include_directive : require
// Winograd F(4x4, 3x3) with 32-bit loads only (shaders/conv2d_winograd.glsl), for devices
// without shaderInt64.
#include "conv2d_winograd.glsl"
