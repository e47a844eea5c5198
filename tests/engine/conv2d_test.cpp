// conv2d forward, backward data, backward weight and bias: GPU against the CPU reference at odd
// sizes, at the model's 180x120, for batch 1 and 3, dilations 1..32 (also larger than the image),
// 3x3 and 1x1, with and without bias, for both weight-load variants; and the reference's
// gradients against finite differences.
#include "engine/ops/conv2d.h"
#include "engine/ops/batchnorm.h"

#include "tests/engine/test_util.h"

namespace kp::test {
namespace {

struct ConvCase {
  std::int64_t n, cin, cout, h, w;
  int k, dilation;
  bool bias;
};

std::string name(const ConvCase& c) {
  return detail::concat("n", c.n, "_", c.cin, "to", c.cout, "_", c.h, "x", c.w, "_k", c.k, "_d", c.dilation,
                        c.bias ? "_bias" : "");
}

void PrintTo(const ConvCase& c, std::ostream* os) { *os << name(c); }

// leaky(y * scale + shift, 0.1) from y's bound: the product, the sum, 0.1f's rounding and the
// slope's product on top.
Fp32Bound epilogue_bound(Fp32Bound yb, const ref::Array& scale, const ref::Array& shift) {
  const std::int64_t per = yb.magnitude.numel() / (yb.magnitude.dim(0) * yb.magnitude.dim(1));
  for (std::size_t i = 0; i < yb.magnitude.v.size(); ++i) {
    const auto c = static_cast<std::size_t>((static_cast<std::int64_t>(i) / per) % yb.magnitude.dim(1));
    yb.magnitude.v[i] = yb.magnitude.v[i] * std::abs(scale.v[c]) + std::abs(shift.v[c]);
  }
  yb.terms += 4;
  return yb;
}

class Conv2d : public ::testing::TestWithParam<std::tuple<ConvCase, int>> {};

TEST_P(Conv2d, ForwardAndBackwardMatchReference) {
  const auto [c, sg] = GetParam();
  if (sg > 0 && !ctx().info().subgroup_shuffle) GTEST_SKIP() << "device has no subgroup shuffle";
  const ops::ConvForwardConfig fcfg{0, 0, 0, sg};
  const ops::ConvWeightConfig wcfg{0, sg};
  const auto x = random_array({c.n, c.cin, c.h, c.w});
  const auto w = random_array({c.cout, c.cin, c.k, c.k}, 0.3f);
  const auto b = random_array({c.cout});
  const auto dy = random_array({c.n, c.cout, c.h, c.w});

  const Tensor tx = to_device(x), tw = to_device(w), tb = c.bias ? to_device(b) : Tensor(), tdy = to_device(dy);
  Tensor y = poisoned({c.n, c.cout, c.h, c.w});
  ops::conv2d_forward(tx, tw, tb, c.dilation, {y}, fcfg);
  Tensor dx = poisoned(x.shape), dw = poisoned(w.shape), db = poisoned(b.shape);
  ops::conv2d_backward_data(tdy, tw, c.dilation, {dx}, fcfg);
  ops::conv2d_backward_weight(tx, tdy, c.dilation, {dw}, wcfg);
  ops::conv2d_backward_bias(tdy, {db});

  const auto ref_y = ref::conv2d(x, w, c.bias ? &b : nullptr, c.dilation);
  const auto g = ref::conv2d_backward(x, w, dy, c.dilation);
  const auto bounds = conv2d_backward_bounds(x, w, dy, c.dilation);
  EXPECT_FP32(y, ref_y, conv2d_bound(x, w, c.bias ? &b : nullptr, c.dilation));
  EXPECT_FP32(dx, g.dx, bounds.dx);
  EXPECT_FP32(dw, g.dw, bounds.dw);
  EXPECT_FP32(db, g.db, bounds.db);
}

const ConvCase kCases[] = {
    {1, 3, 5, 5, 7, 3, 1, true},
    {3, 3, 5, 5, 7, 3, 2, false},
    {1, 4, 6, 5, 7, 3, 8, true},  // d > image
    {3, 4, 6, 33, 17, 3, 1, false},
    {1, 4, 6, 33, 17, 3, 3, true},
    {3, 5, 9, 33, 17, 3, 16, false},
    {1, 6, 8, 33, 17, 3, 32, true},
    {1, 6, 8, 120, 180, 3, 1, true},
    {3, 6, 8, 120, 180, 3, 4, false},
    {1, 8, 4, 120, 180, 3, 32, false},
    {3, 7, 10, 33, 17, 1, 1, true},
    {1, 16, 3, 120, 180, 1, 1, true},
    {1, 40, 36, 17, 23, 3, 2, false},
    // Even widths with even dilations: the 64-bit paired loads (shaders/pairs.glsl).
    {3, 5, 7, 10, 12, 3, 2, true},
    {2, 6, 20, 8, 16, 3, 4, false},
};

INSTANTIATE_TEST_SUITE_P(Cases, Conv2d, ::testing::Combine(::testing::ValuesIn(kCases), ::testing::Values(0, 8)),
                         [](const auto& info) {
                           return name(std::get<0>(info.param)) + "_sg" + std::to_string(std::get<1>(info.param));
                         });

// Kernel variants: forward, backward data (the same kernel on flipped weights) and the fused
// epilogue, at every case above, with accumulation. The tile kernel (pb x px outputs spaced by
// the dilation, shaders/conv2d_tile.comp) with and without subgroup-shared weights; the direct
// kernel with two adjacent columns per invocation (nx 2: paired input loads where aligned) and
// with weight pairs (cob/sg even) or single weight loads (cob/sg odd).
// Winograd F(4x4, 3x3) with weight pairs (cob/sg even), single weight loads (cob/sg odd) and
// vec4 weights (sg 0); at 1x1 cases it runs the direct kernel.
struct Variant {
  int cob, pb, px, nx, sg, wino = 0;
};
std::string name(const Variant& t) {
  if (t.wino) return detail::concat("winograd", t.wino, "_cob", t.cob, "_sg", t.sg);
  return t.px ? detail::concat("tile_cob", t.cob, "_", t.pb, "x", t.px, "_sg", t.sg)
              : detail::concat("direct_cob", t.cob, "_pb", t.pb, "_nx", t.nx, "_sg", t.sg);
}
void PrintTo(const Variant& t, std::ostream* os) { *os << name(t); }
class Conv2dVariants : public ::testing::TestWithParam<std::tuple<ConvCase, Variant>> {};

TEST_P(Conv2dVariants, ForwardBackwardDataAndEpilogueMatchReference) {
  const auto [c, t] = GetParam();
  if (t.sg > 0 && !ctx().info().subgroup_shuffle) GTEST_SKIP() << "device has no subgroup shuffle";
  const ops::ConvForwardConfig cfg{t.cob, t.pb, t.wino ? 8 : 32, t.sg, t.px, t.nx, t.wino};
  const auto x = random_array({c.n, c.cin, c.h, c.w});
  const auto w = random_array({c.cout, c.cin, c.k, c.k}, 0.3f);
  const auto b = random_array({c.cout}), scale = random_array({c.cout}), shift = random_array({c.cout});
  const auto dy = random_array({c.n, c.cout, c.h, c.w});
  const auto dx0 = random_array(x.shape);
  const Tensor tx = to_device(x), tw = to_device(w), tb = c.bias ? to_device(b) : Tensor();
  Tensor y = poisoned({c.n, c.cout, c.h, c.w});
  ops::conv2d_forward(tx, tw, tb, c.dilation, {y}, cfg);
  Tensor dx = to_device(dx0);  // accumulates
  ops::conv2d_backward_data(to_device(dy), tw, c.dilation, {dx, true}, cfg);
  const Tensor fused = ops::conv2d_fused(tx, tw, tb, c.dilation, {to_device(scale), to_device(shift), 0.1f}, cfg);

  const auto ref_y = ref::conv2d(x, w, c.bias ? &b : nullptr, c.dilation);
  auto ref_dx = ref::conv2d_backward(x, w, dy, c.dilation).dx;
  for (std::size_t i = 0; i < ref_dx.v.size(); ++i) ref_dx.v[i] += dx0.v[i];
  const auto ref_fused = ref::leaky_relu(ref::channel_affine(ref_y, scale, shift), 0.1);
  if (t.wino) {
    // Winograd's transforms are not sums of the inputs' products, so the element-wise bound does
    // not model them: its rows stay at the statistical bound Conv2dOp.WinogradErrorBound measures.
    // Mutation: the weight transform's first coefficient (G's 1/4) off by 1e-4 relative gives
    // errors of 5-7e-5: every row fails here.
    EXPECT_LT(rel_l2(y, ref_y), 8e-6) << "forward";
    EXPECT_LT(rel_l2(dx, ref_dx), 8e-6) << "backward data";
    EXPECT_LT(rel_l2(fused, ref_fused), 8e-6) << "fused epilogue";
    return;
  }
  const Fp32Bound yb = conv2d_bound(x, w, c.bias ? &b : nullptr, c.dilation);
  Fp32Bound dxb = conv2d_backward_bounds(x, w, dy, c.dilation).dx;
  for (std::size_t i = 0; i < dxb.magnitude.v.size(); ++i) dxb.magnitude.v[i] += std::abs(dx0.v[i]);
  dxb.terms += 1;
  EXPECT_FP32(y, ref_y, yb);
  EXPECT_FP32(dx, ref_dx, dxb);
  EXPECT_FP32(fused, ref_fused, epilogue_bound(yb, scale, shift));
}

INSTANTIATE_TEST_SUITE_P(
    Cases, Conv2dVariants,
    ::testing::Combine(::testing::ValuesIn(kCases),
                       ::testing::Values(Variant{8, 4, 2, 1, 8}, Variant{16, 3, 3, 1, 8}, Variant{4, 2, 4, 1, 0},
                                         Variant{16, 2, 0, 2, 8}, Variant{24, 3, 0, 2, 8}, Variant{8, 3, 0, 2, 0},
                                         Variant{16, 1, 0, 1, 8, 4}, Variant{8, 1, 0, 1, 8, 4},
                                         Variant{8, 1, 0, 1, 0, 4})),
    [](const auto& info) { return name(std::get<0>(info.param)) + "_" + name(std::get<1>(info.param)); });

// Views that start at an odd float offset cannot take 64-bit pairs: the kernels fall back to
// single loads and stay exact.
TEST(Conv2dOp, MisalignedViewsFallBackToSingleLoads) {
  const Shape xs{2, 3, 6, 8}, ws{16, 3, 3, 3}, ys{2, 16, 6, 8};
  const auto x = random_array(xs), w = random_array(ws, 0.3f), dy = random_array(ys);
  auto odd_view = [](const ref::Array& a) {
    std::vector<float> v(a.v.size() + 1, 0.0f);
    std::copy(a.v.begin(), a.v.end(), v.begin() + 1);
    return Tensor::from(ctx(), {static_cast<std::int64_t>(v.size())}, v).slice(1, a.numel()).reshape(a.shape);
  };
  const Tensor tx = odd_view(x), tdy = odd_view(dy), tw = to_device(w);
  ASSERT_NE(tx.address() % 8, 0u);
  for (int sg : {0, 8}) {
    if (sg > 0 && !ctx().info().subgroup_shuffle) continue;
    Tensor y = poisoned(ys), dw = poisoned(ws);
    ops::conv2d_forward(tx, tw, {}, 2, {y}, {16, 2, 32, sg, 0, 2});
    ops::conv2d_backward_weight(tx, tdy, 2, {dw}, {16, sg});
    EXPECT_FP32(y, ref::conv2d(x, w, nullptr, 2), conv2d_bound(x, w, nullptr, 2));
    EXPECT_FP32(dw, ref::conv2d_backward(x, w, dy, 2).dw, conv2d_backward_bounds(x, w, dy, 2).dw);
  }
}

TEST(Conv2dOp, AccumulateAddsIntoOutput) {
  const auto x = random_array({2, 3, 9, 11});
  const auto w = random_array({4, 3, 3, 3});
  const auto base = random_array({2, 4, 9, 11});
  Tensor y = to_device(base);
  ops::conv2d_forward(to_device(x), to_device(w), {}, 2, {y, true});
  auto expect = ref::conv2d(x, w, nullptr, 2);
  Fp32Bound yb = conv2d_bound(x, w, nullptr, 2);
  for (std::size_t i = 0; i < expect.v.size(); ++i) {
    expect.v[i] += base.v[i];
    yb.magnitude.v[i] += std::abs(base.v[i]);
  }
  yb.terms += 1;
  EXPECT_FP32(y, expect, yb);

  const auto dy = random_array({2, 4, 9, 11});
  const auto dw0 = random_array(w.shape);
  Tensor dw = to_device(dw0);
  ops::conv2d_backward_weight(to_device(x), to_device(dy), 2, {dw, true});
  auto g = ref::conv2d_backward(x, w, dy, 2);
  Fp32Bound dwb = conv2d_backward_bounds(x, w, dy, 2).dw;
  for (std::size_t i = 0; i < g.dw.v.size(); ++i) {
    g.dw.v[i] += dw0.v[i];
    dwb.magnitude.v[i] += std::abs(dw0.v[i]);
  }
  dwb.terms += 1;
  EXPECT_FP32(dw, g.dw, dwb);
}

// The fp32 error Winograd F(4x4, 3x3) reaches, against the direct kernel's, on the paper
// model's layer (48 -> 48 channels) and the CPU recipe's (16 -> 16), dilated and not: its
// transforms scale values by up to 10x (B and A have entries 4, 5 and 8), so it rounds about 10x
// more. Measured on lavapipe: direct 2-4e-7, Winograd 1.1-1.6e-6 relative L2; the bounds leave
// a margin of 3-5x.
TEST(Conv2dOp, WinogradErrorBound) {
  struct Layer {
    std::int64_t c, h, w;
    int d;
  };
  for (const Layer l : {Layer{48, 40, 44, 1}, Layer{48, 40, 44, 4}, Layer{16, 80, 96, 2}}) {
    SCOPED_TRACE(detail::concat(l.c, " channels ", l.h, "x", l.w, " dilation ", l.d));
    const auto x = random_array({1, l.c, l.h, l.w}), w = random_array({l.c, l.c, 3, 3}, 0.1f);
    const auto expect = ref::conv2d(x, w, nullptr, l.d);
    const Tensor tx = to_device(x), tw = to_device(w);
    Tensor direct = poisoned(expect.shape), wino = poisoned(expect.shape);
    ops::conv2d_forward(tx, tw, {}, l.d, {direct}, {16, 2, 16, -1, 0, 2});
    ops::conv2d_forward(tx, tw, {}, l.d, {wino}, {16, 1, 8, -1, 0, 1, 4});
    const double e_direct = rel_l2(direct, expect), e_wino = rel_l2(wino, expect);
    std::printf("relative L2 error: direct %.2e, Winograd F(4x4, 3x3) %.2e\n", e_direct, e_wino);
    EXPECT_LT(e_direct, 1e-6);
    EXPECT_LT(e_wino, 8e-6);
  }
}

TEST(Conv2dOp, FusedEpilogueMatchesReference) {
  for (int sg : {0, 8}) {
    const auto x = random_array({2, 5, 33, 17}), w = random_array({12, 5, 3, 3}), b = random_array({12});
    const auto scale = random_array({12}), shift = random_array({12});
    auto expect = ref::leaky_relu(ref::channel_affine(ref::conv2d(x, w, &b, 3), scale, shift), 0.1);
    const Tensor y = ops::conv2d_fused(to_device(x), to_device(w), to_device(b), 3,
                                       {to_device(scale), to_device(shift), 0.1f}, {0, 0, 0, sg});
    EXPECT_FP32(y, expect, epilogue_bound(conv2d_bound(x, w, &b, 3), scale, shift));
  }
}

TEST(BatchNormFold, MatchesTheInferenceMap) {
  const auto gamma = random_array({6}), beta = random_array({6}), rm = random_array({6});
  auto rv = random_array({6});
  for (auto& v : rv.v) v = std::abs(v) + 0.2;
  const ops::FoldedBatchNorm f =
      ops::batch_norm_fold({to_device(gamma), to_device(beta), to_device(rm), to_device(rv), 0.9f, 1e-3f});
  ref::Array scale({6}), shift({6});
  for (std::size_t c = 0; c < 6; ++c) {
    scale.v[c] = gamma.v[c] / std::sqrt(rv.v[c] + 1e-3);
    shift.v[c] = beta.v[c] - rm.v[c] * scale.v[c];
  }
  // scale = gamma inversesqrt(rv + eps): the add, the product and inversesqrt's 2 ULP (and 1e-3f
  // is not 1e-3); shift = beta - rm scale on top of scale's error.
  const Fp32Bound sb{3, fp32::kInverseSqrt, abs(scale)};
  ref::Array shift_mag({6});
  for (std::size_t c = 0; c < 6; ++c) shift_mag.v[c] = std::abs(beta.v[c]) + std::abs(rm.v[c] * scale.v[c]);
  EXPECT_FP32(f.scale, scale, sb);
  EXPECT_FP32(f.shift, shift, (Fp32Bound{5, fp32::kInverseSqrt, shift_mag}));
}

TEST(Conv2dReference, GradientsMatchFiniteDifferences) {
  for (int k : {1, 3}) {
    for (int d : {1, 2, 5}) {
      const auto x = random_array({2, 3, 5, 6});
      const auto w = random_array({4, 3, k, k});
      const auto b = random_array({4});
      const auto dy = random_array({2, 4, 5, 6});
      const auto g = ref::conv2d_backward(x, w, dy, d);
      EXPECT_LT(gradient_error([&](const ref::Array& v) { return ref::conv2d(v, w, &b, d); }, x, dy, g.dx), 1e-6);
      EXPECT_LT(gradient_error([&](const ref::Array& v) { return ref::conv2d(x, v, &b, d); }, w, dy, g.dw), 1e-6);
      EXPECT_LT(gradient_error([&](const ref::Array& v) { return ref::conv2d(x, w, &v, d); }, b, dy, g.db), 1e-6);
    }
  }
}

}  // namespace
}  // namespace kp::test
