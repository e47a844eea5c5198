// The forward convolution kernels' shared parts (conv2d_direct.glsl, conv2d_tile.comp): their push
// constants (ForwardPush in engine/ops/conv2d.cpp) and the output store with bias and epilogue.
// Include after common.glsl and after declaring the EPILOGUE constant.

layout(push_constant) uniform Push {
  Floats x;
  Vec4s w4;       // packed weights, as vec4
  Floats w1;      // the same, as floats
  Floats bias;
  Floats y;
  Floats scale;   // EPILOGUE 1
  Floats shift;
  uint n;
  uint cin;
  uint cout;
  uint h;
  uint width;
  int dilation;
  uint cout_pad;
  uint has_bias;
  uint accumulate;
  float slope;    // EPILOGUE 1: leaky ReLU slope
} p;

// Output channel co's epilogue parameters: (bias, scale, shift); bias 0 without one, scale 1
// and shift 0 without the epilogue. Loaded once per channel, not once per output.
vec3 conv_channel(uint co) {
  vec3 q = vec3(0.0, 1.0, 0.0);
  if (p.has_bias != 0) q.x = p.bias.v[co];
  if (EPILOGUE == 1) q.yz = vec2(p.scale.v[co], p.shift.v[co]);
  return q;
}

// acc + bias through the epilogue (y = leaky(v * scale + shift)).
float conv_finish(float acc, vec3 q) {
  float v = acc + q.x;
  if (EPILOGUE == 1) {
    v = v * q.y + q.z;
    v = v > 0.0 ? v : p.slope * v;
  }
  return v;
}

uint conv_out_index(uint b, uint co, int yy, int xx) { return ((b * p.cout + co) * p.h + uint(yy)) * p.width + uint(xx); }

// y.v[o] (+)= v; y is read only when accumulating.
void conv_write(uint o, float v) {
  if (p.accumulate != 0) p.y.v[o] += v;
  else p.y.v[o] = v;
}

// y[b, co, yy, xx] (+)= acc + bias[co], through the epilogue.
void conv_store(uint b, uint co, int yy, int xx, float acc) {
  conv_write(conv_out_index(b, co, yy, xx), conv_finish(acc, conv_channel(co)));
}
