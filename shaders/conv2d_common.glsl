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

// y[b, co, yy, xx] (+)= acc + bias[co], through the epilogue.
void conv_store(uint b, uint co, int yy, int xx, float acc) {
  float v = acc;
  if (p.has_bias != 0) v += p.bias.v[co];
  if (EPILOGUE == 1) {
    v = v * p.scale.v[co] + p.shift.v[co];
    v = v > 0.0 ? v : p.slope * v;
  }
  const uint o = ((b * p.cout + co) * p.h + uint(yy)) * p.width + uint(xx);
  p.y.v[o] = p.accumulate != 0 ? p.y.v[o] + v : v;
}
