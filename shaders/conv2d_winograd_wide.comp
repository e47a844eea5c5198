#version 450
#extension GL_GOOGLE_include_directive : require
// Winograd F(4x4, 3x3) with 64-bit weight pairs (shaders/conv2d_winograd.glsl), for devices with
// shaderInt64.
#define KP_WIDE_LOADS 1
#include "conv2d_winograd.glsl"
