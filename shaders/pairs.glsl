// Two adjacent floats in one load (or store). In the wide kernel variants (KP_WIDE_LOADS, devices with
// shaderInt64) that is one 64-bit load: lavapipe (Mesa 22.3) runs every load as a loop over the
// lanes, one loop per 32-bit component, so a kernel pays for loops, not bytes, and a 64-bit load
// halves them. Elsewhere it is two 32-bit loads. Include after common.glsl.
#ifdef KP_WIDE_LOADS
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
layout(buffer_reference, std430, buffer_reference_align = 8) buffer Pairs { uint64_t v[]; };
// f.v[i], f.v[i + 1]; i even and f 8-byte aligned (the host checks, see engine/ops/conv2d.cpp).
vec2 load_pair(Floats f, uint i) { return uintBitsToFloat(unpackUint2x32(Pairs(uint64_t(f)).v[i >> 1])); }
void store_pair(Floats f, uint i, vec2 v) { Pairs(uint64_t(f)).v[i >> 1] = packUint2x32(floatBitsToUint(v)); }
#else
vec2 load_pair(Floats f, uint i) { return vec2(f.v[i], f.v[i + 1u]); }
void store_pair(Floats f, uint i, vec2 v) {
  f.v[i] = v.x;
  f.v[i + 1u] = v.y;
}
#endif
