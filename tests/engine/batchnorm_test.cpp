// Batch norm: training forward (batch statistics, running-stat update), inference forward, both
// backwards, with and without scale; GPU against the reference, reference against finite
// differences.
#include "engine/ops/batchnorm.h"

#include "tests/engine/test_util.h"

namespace kp::test {
namespace {

struct BnCase {
  Shape shape;
  bool scale;
};

void PrintTo(const BnCase& c, std::ostream* os) { *os << c.shape.str() << (c.scale ? " with scale" : ""); }

class BatchNorm : public ::testing::TestWithParam<BnCase> {};

// Inputs shifted off zero, as floats (what the device holds), and positive variances.
ref::Array off_zero(ref::Array x) {
  for (auto& v : x.v) v += 0.5;  // a non-zero mean, so centring matters
  return float_exact(std::move(x));
}
ref::Array variances(ref::Array v, double floor) {
  for (auto& e : v.v) e = std::abs(e) + floor;
  return float_exact(std::move(v));
}
// The constants as the device takes them (1e-5f is not 1e-5).
double as_float(double v) { return static_cast<float>(v); }

// A bound with `extra` added to its magnitude (an accumulating output's previous value): one
// more term.
Fp32Bound plus(Fp32Bound b, const ref::Array& extra) {
  for (std::size_t i = 0; i < b.magnitude.v.size(); ++i) b.magnitude.v[i] += std::abs(extra.v[i]);
  b.terms += 1;
  return b;
}

// leaky(y): one more product (and 0.1f's rounding).
Fp32Bound leaky(Fp32Bound b) {
  b.terms += 2;
  return b;
}

TEST_P(BatchNorm, TrainingForwardBackwardAndRunningStats) {
  const auto [shape, scale] = GetParam();
  const std::int64_t c = shape[1];
  const double eps = as_float(1e-5), momentum = as_float(0.9);
  const auto x = off_zero(random_array(shape, 2.0f));
  const auto gamma = random_array({c}), beta = random_array({c}), dy = random_array(shape);
  auto rm = random_array({c}), rv = variances(random_array({c}), 0.5);
  const auto bounds = batch_norm_train_bounds(x, scale ? &gamma : nullptr, beta, eps, dy, &rm, &rv, momentum);

  Tensor tg = scale ? to_device(gamma) : Tensor();
  ops::BatchNormArgs args{
      tg, to_device(beta), to_device(rm), to_device(rv), static_cast<float>(momentum), static_cast<float>(eps)};
  Tensor y = poisoned(shape);
  const auto saved = ops::batch_norm_train(to_device(x), args, y);
  Tensor dx = poisoned(shape), dg = poisoned({c}), db = poisoned({c});
  ops::batch_norm_backward(to_device(x), to_device(dy), args, saved, true, {dx}, {scale ? dg : Tensor()}, {db});

  const auto f = ref::batch_norm_train(x, scale ? &gamma : nullptr, beta, eps);
  const auto g = ref::batch_norm_backward_train(x, scale ? &gamma : nullptr, f, dy);
  ref::batch_norm_update_running(rm, rv, f, momentum, shape[0] * shape[2] * shape[3]);
  EXPECT_FP32(y, f.y, bounds.y);
  EXPECT_FP32(saved.mean, f.mean, bounds.mean);
  EXPECT_FP32(saved.invstd, f.invstd, bounds.invstd);
  EXPECT_FP32(args.running_mean, rm, bounds.running_mean);
  EXPECT_FP32(args.running_var, rv, bounds.running_var);
  EXPECT_FP32(dx, g.dx, bounds.dx);
  EXPECT_FP32(db, g.dbeta, bounds.dbeta);
  if (scale) EXPECT_FP32(dg, g.dgamma, bounds.dgamma);
}

TEST_P(BatchNorm, InferenceForwardAndBackward) {
  const auto [shape, scale] = GetParam();
  const std::int64_t c = shape[1];
  const double eps = as_float(1e-3);
  const auto x = random_array(shape), gamma = random_array({c}), beta = random_array({c}), dy = random_array(shape);
  const auto rm = random_array({c}), rv = variances(random_array({c}), 0.1);
  const auto bounds = batch_norm_eval_bounds(x, scale ? &gamma : nullptr, beta, rm, rv, eps, dy);
  Tensor tg = scale ? to_device(gamma) : Tensor();
  ops::BatchNormArgs args{tg, to_device(beta), to_device(rm), to_device(rv), 0.99f, static_cast<float>(eps)};
  Tensor y = poisoned(shape);
  const auto saved = ops::batch_norm_eval(to_device(x), args, y);
  Tensor dx = poisoned(shape), dg = poisoned({c}), db = poisoned({c});
  ops::batch_norm_backward(to_device(x), to_device(dy), args, saved, false, {dx}, {scale ? dg : Tensor()}, {db});
  EXPECT_FP32(y, ref::batch_norm_eval(x, scale ? &gamma : nullptr, beta, rm, rv, eps), bounds.y);
  const auto g = ref::batch_norm_backward_eval(x, scale ? &gamma : nullptr, rm, rv, eps, dy);
  EXPECT_FP32(dx, g.dx, bounds.dx);
  EXPECT_FP32(db, g.dbeta, bounds.dbeta);
  if (scale) EXPECT_FP32(dg, g.dgamma, bounds.dgamma);
  // Inference leaves the running statistics alone.
  EXPECT_FP32(args.running_mean, rm, exact(rm));
  EXPECT_FP32(args.running_var, rv, exact(rv));
}

// The fused activation (y = leaky(bn(x)), in place over x) against the reference, and the input
// recovered from that output against the x that went in.
TEST_P(BatchNorm, LeakyReluInPlaceAndInputFromOutput) {
  const auto [shape, scale] = GetParam();
  const std::int64_t c = shape[1];
  const double eps = as_float(1e-5), slope = 0.1;
  const auto x = off_zero(random_array(shape, 2.0f));
  const auto gamma = random_scales(c), beta = random_array({c});
  Tensor tg = scale ? to_device(gamma) : Tensor();
  ops::BatchNormArgs args{tg,   to_device(beta),        Tensor::zeros(ctx(), {c}), Tensor::full(ctx(), {c}, 1.0f),
                          0.9f, static_cast<float>(eps)};
  Tensor io = to_device(x);
  const auto saved = ops::batch_norm_train(io, args, io, true, static_cast<float>(slope));
  const auto f = ref::batch_norm_train(x, scale ? &gamma : nullptr, beta, eps);
  const auto bounds = batch_norm_train_bounds(x, scale ? &gamma : nullptr, beta, eps, x);
  EXPECT_FP32(io, ref::leaky_relu(f.y, slope), leaky(bounds.y));
  Tensor back = ops::batch_norm_input_from_output(io, args, saved, static_cast<float>(slope));
  // x = (leaky^-1(y) - beta) / (gamma invstd) + mean: y's error (the slope's division undoes its
  // product) over gamma invstd, the division, the mean's add.
  Fp32Bound xb{bounds.y.terms + 6, bounds.y.ulps + 2 * fp32::kDivide, ref::Array(x.shape)};
  const std::int64_t hw = shape[2] * shape[3];
  for (std::size_t i = 0; i < x.v.size(); ++i) {
    const auto ch = static_cast<std::size_t>((static_cast<std::int64_t>(i) / hw) % c);
    const double gi = (scale ? std::abs(gamma.v[ch]) : 1.0) * f.invstd.v[ch];
    xb.magnitude.v[i] = bounds.y.magnitude.v[i] / gi + std::abs(x.v[i]);
  }
  EXPECT_FP32(back, x, xb);
  EXPECT_THROW(ops::batch_norm_input_from_output(io, args, saved, 0.0f), Error);
}

// The backward of leaky(bn(x)) from its in-place output y and dy alone, against the reference
// chain (leaky ReLU backward, then the batch norm backward from x), training and inference, into
// poisoned and into accumulating outputs.
TEST_P(BatchNorm, LeakyReluBackwardFromOutput) {
  const auto [shape, scale] = GetParam();
  const std::int64_t c = shape[1];
  const double eps = as_float(1e-5), slope = as_float(0.2);
  const auto x = off_zero(random_array(shape, 2.0f));
  const auto gamma = random_scales(c), beta = random_array({c}), dy = random_array(shape), dx0 = random_array(shape);
  const auto rv = variances(random_array({c}), 0.5);
  const auto rm = random_array({c});
  for (const bool training : {true, false}) {
    SCOPED_TRACE(training ? "training" : "inference");
    Tensor tg = scale ? to_device(gamma) : Tensor();
    ops::BatchNormArgs args{tg, to_device(beta), to_device(rm), to_device(rv), 0.9f, static_cast<float>(eps)};
    Tensor io = to_device(x);
    const auto saved = training ? ops::batch_norm_train(io, args, io, false, static_cast<float>(slope))
                                : ops::batch_norm_eval(io, args, io, static_cast<float>(slope));
    Tensor dx = poisoned(shape), dg = poisoned({c}), db = poisoned({c}), acc = to_device(dx0);
    ops::batch_norm_leaky_relu_backward(io, to_device(dy), args, saved, training, static_cast<float>(slope), {dx},
                                        {scale ? dg : Tensor()}, {db});
    ops::batch_norm_leaky_relu_backward(io, to_device(dy), args, saved, training, static_cast<float>(slope),
                                        {acc, true}, {}, {});

    // The slope at an output within rounding of 0 follows the sign the device computed: among
    // 10^5 elements a float can land on the other side of the kink from the double reference.
    const auto dz = ref::leaky_relu_backward(ref::Array::from(shape, io.download()), dy, slope);
    ref::BatchNormGrads g;
    const ref::Array* gp = scale ? &gamma : nullptr;
    if (training) {
      const auto f = ref::batch_norm_train(x, gp, beta, eps);
      g = ref::batch_norm_backward_train(x, gp, f, dz);
    } else {
      g = ref::batch_norm_backward_eval(x, gp, rm, rv, eps, dz);
    }
    // x - mean comes back from the output y (see batchnorm_sums.glsl MODE 3), with y's error.
    const auto bounds =
        training ? batch_norm_train_bounds(x, gp, beta, eps, dz) : batch_norm_eval_bounds(x, gp, beta, rm, rv, eps, dz);
    EXPECT_FP32(dx, g.dx, bounds.dx);
    EXPECT_FP32(db, g.dbeta, bounds.dbeta);
    if (scale) EXPECT_FP32(dg, g.dgamma, bounds.dgamma);
    ref::Array sum = dx0;
    for (std::size_t i = 0; i < sum.v.size(); ++i) sum.v[i] += g.dx.v[i];
    EXPECT_FP32(acc, sum, plus(bounds.dx, dx0));
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, BatchNorm,
                         ::testing::Values(BnCase{{1, 3, 5, 7}, false}, BnCase{{3, 4, 5, 7}, true},
                                           BnCase{{3, 5, 33, 17}, false}, BnCase{{1, 6, 120, 180}, true},
                                           BnCase{{3, 2, 120, 180}, false}));

// The training statistics take one pass (each plane's mean and squared deviations about its first
// element, merged per channel): far from zero, where sum x^2 - (sum x)^2 / M loses most digits in
// fp32 (3e-4 to 7 % error in these checks), they must still match the reference at the bound of
// the one-pass algorithm (fp32_bound.cpp), which does not grow with the offset. y's bound does:
// the fp32 mean itself limits y to ulp(mean) / std.
TEST(BatchNorm, OnePassStatisticsStayExactFarFromZero) {
  for (const float offset : {100.0f, -40.0f, 2000.0f}) {
    const Shape shape{4, 3, 17, 21};
    auto x = random_array(shape, 1.0f);
    for (std::size_t i = 0; i < x.v.size(); ++i)
      x.v[i] += offset * (1 + static_cast<float>((i / (17 * 21)) % 3));  // channel c: offset * (c + 1)
    x = float_exact(std::move(x));
    const auto beta = random_array({3});
    ops::BatchNormArgs args{Tensor(), to_device(beta), to_device(random_array({3})), to_device(random_array({3})), 0.9f,
                            1e-5f};
    Tensor y = poisoned(shape);
    const auto saved = ops::batch_norm_train(to_device(x), args, y);
    const auto f = ref::batch_norm_train(x, nullptr, beta, as_float(1e-5));
    const auto bounds = batch_norm_train_bounds(x, nullptr, beta, as_float(1e-5), x);
    EXPECT_FP32(saved.mean, f.mean, bounds.mean);
    EXPECT_FP32(saved.invstd, f.invstd, bounds.invstd);
    EXPECT_FP32(y, f.y, bounds.y);
  }
}

TEST(BatchNormReference, GradientsMatchFiniteDifferences) {
  const Shape s{2, 3, 4, 5};
  const auto x = random_array(s), gamma = random_array({3}), beta = random_array({3}), dy = random_array(s);
  const double eps = 1e-3;
  const auto f = ref::batch_norm_train(x, &gamma, beta, eps);
  const auto g = ref::batch_norm_backward_train(x, &gamma, f, dy);
  auto y_of_x = [&](const ref::Array& v) { return ref::batch_norm_train(v, &gamma, beta, eps).y; };
  auto y_of_g = [&](const ref::Array& v) { return ref::batch_norm_train(x, &v, beta, eps).y; };
  auto y_of_b = [&](const ref::Array& v) { return ref::batch_norm_train(x, &gamma, v, eps).y; };
  EXPECT_LT(gradient_error(y_of_x, x, dy, g.dx, 200), 1e-6);
  EXPECT_LT(gradient_error(y_of_g, gamma, dy, g.dgamma), 1e-6);
  EXPECT_LT(gradient_error(y_of_b, beta, dy, g.dbeta), 1e-6);

  ref::Array rm = random_array({3}), rv = random_array({3});
  for (auto& v : rv.v) v = std::abs(v) + 0.1;
  const auto ge = ref::batch_norm_backward_eval(x, &gamma, rm, rv, eps, dy);
  auto e_of_x = [&](const ref::Array& v) { return ref::batch_norm_eval(v, &gamma, beta, rm, rv, eps); };
  auto e_of_g = [&](const ref::Array& v) { return ref::batch_norm_eval(x, &v, beta, rm, rv, eps); };
  EXPECT_LT(gradient_error(e_of_x, x, dy, ge.dx), 1e-6);
  EXPECT_LT(gradient_error(e_of_g, gamma, dy, ge.dgamma), 1e-6);
}

// Views that start 4 bytes into their storage cannot take the 64-bit pair loads: the kernels
// must fall back to single loads and give the same results as aligned tensors.
TEST(BatchNormViews, MisalignedViewsFallBackToSingleLoads) {
  const Shape s{2, 3, 4, 6};  // even planes: aligned tensors take the pair loads
  const std::int64_t n = 2 * 3 * 4 * 6;
  const auto x = random_array(s, 2.0f), dy = random_array(s), beta = random_array({3});
  auto shifted = [&](const ref::Array& a) {
    ref::Array big({n + 1});
    for (std::int64_t i = 0; i < n; ++i) big.v[static_cast<std::size_t>(i + 1)] = a.v[static_cast<std::size_t>(i)];
    return to_device(big).slice(1, n).reshape(s);
  };
  ops::BatchNormArgs args{Tensor(), to_device(beta), Tensor::zeros(ctx(), {3}), Tensor::full(ctx(), {3}, 1.0f), 0.9f,
                          1e-5f};
  Tensor xm = shifted(x);
  ASSERT_NE(xm.address() % 8, 0u);
  const auto saved = ops::batch_norm_train(xm, args, xm, false, 0.1f);
  const auto f = ref::batch_norm_train(x, nullptr, beta, as_float(1e-5));
  const auto dz = ref::leaky_relu_backward(ref::Array::from(s, xm.download()), dy, 0.1);
  const auto bounds = batch_norm_train_bounds(x, nullptr, beta, as_float(1e-5), dz);
  EXPECT_FP32(xm, ref::leaky_relu(f.y, 0.1), leaky(bounds.y));
  Tensor dx = shifted(random_array(s));
  ops::batch_norm_leaky_relu_backward(xm, shifted(dy), args, saved, true, 0.1f, {dx}, {}, {});
  EXPECT_FP32(dx, ref::batch_norm_backward_train(x, nullptr, f, dz).dx, bounds.dx);
}

}  // namespace
}  // namespace kp::test
