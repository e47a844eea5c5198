#version 450
#extension GL_GOOGLE_include_directive : require
// Batch norm's elementwise parts (shaders/batchnorm.glsl) with two 32-bit loads per pair.
#include "batchnorm.glsl"
