// Adam and SGD device kernels against the reference, over several steps, with clipping by norm
// and weight decay.
#include "engine/optim.h"

#include <cmath>

#include "tests/engine/test_util.h"

namespace kp::test {
namespace {

// One step's bounds, from the state before it. The clipped gradient (g + 2 wd w) c, c =
// min(1, clip / ||g + 2 wd w||), carries the norm's N-term sum, its sqrt and division; Adam's m =
// b1 m + (1 - b1) g and v = b2 v + (1 - b2) g^2 of it add their products; the weight's step
// lr_t m / (sqrt(v) + eps) has m's error, half of v's relative error, the sqrt, the add and the
// division, and lr_t's own roundings on the host. The reference then continues from the device's
// state, so that every step is checked from exactly what the device held.
struct StepBounds {
  Fp32Bound w, m, v;
};

ref::Array clipped_magnitude(const ref::Array& w, const ref::Array& g, double clip, double wd) {
  double sq = 0;
  for (std::size_t i = 0; i < g.v.size(); ++i) {
    const double d = g.v[i] + 2 * wd * w.v[i];
    sq += d * d;
  }
  const double c = clip > 0 && std::sqrt(sq) > clip ? clip / std::sqrt(sq) : 1.0;
  ref::Array out(g.shape);
  for (std::size_t i = 0; i < g.v.size(); ++i) out.v[i] = (std::abs(g.v[i]) + std::abs(2 * wd * w.v[i])) * c;
  return out;
}

StepBounds adam_bounds(const ref::Array& w0, const ref::Array& g, const ref::Array& m0, const ref::Array& v0,
                       const ref::Array& m1, const ref::Array& v1, double lr_t, double b1, double b2, double eps,
                       double clip, double wd) {
  const double terms = static_cast<double>(g.numel()) + 10, ulps = fp32::kSqrt + fp32::kDivide;
  const ref::Array gm = clipped_magnitude(w0, g, clip, wd);
  StepBounds b{{2 * terms + 16, ulps + fp32::kSqrt + fp32::kDivide, ref::Array(w0.shape)},
               {terms, ulps, ref::Array(w0.shape)},
               {2 * terms, 2 * ulps, ref::Array(w0.shape)}};
  for (std::size_t i = 0; i < w0.v.size(); ++i) {
    b.m.magnitude.v[i] = b1 * std::abs(m0.v[i]) + (1 - b1) * gm.v[i];
    b.v.magnitude.v[i] = b2 * v0.v[i] + (1 - b2) * gm.v[i] * gm.v[i];
    const double relative_v = v1.v[i] > 0 ? b.v.magnitude.v[i] / v1.v[i] : 1.0;
    b.w.magnitude.v[i] =
        std::abs(w0.v[i]) + lr_t * (b.m.magnitude.v[i] + std::abs(m1.v[i]) * relative_v) / (std::sqrt(v1.v[i]) + eps);
  }
  return b;
}

double adam_lr_t(double lr, std::int64_t t, double b1, double b2) {
  return lr * std::sqrt(1 - std::pow(b2, static_cast<double>(t))) / (1 - std::pow(b1, static_cast<double>(t)));
}

// The device's state as the reference's next starting point.
ref::Array held(const Tensor& t) { return ref::Array::from(t.shape(), t.download()); }

// The constants as the device takes them.
constexpr double kB1 = 0.9f, kB2 = 0.999f, kEps = 1e-8f;

TEST(Adam, StepsMatchReferenceWithClipAndWeightDecay) {
  const Shape s{5, 3, 3, 3};
  const double wd = 1e-2f;
  auto w = random_array(s), m = ref::Array(s), v = ref::Array(s);
  Var param = make_var(to_device(w), true, "w");
  AdamOptions opt{0.9f, 0.999f, 1e-8f, 2.0f};
  Adam adam({{param, 1e-2f}}, opt);
  for (int t = 1; t <= 4; ++t) {
    SCOPED_TRACE(detail::concat("step ", t));
    const auto g = random_array(s, t % 2 ? 3.0f : 0.05f);  // one step clipped, one not
    param->grad = to_device(g);
    param->has_grad = true;
    const float lr = 1e-3f * static_cast<float>(t);
    adam.step(lr);
    const ref::Array w0 = w, m0 = m, v0 = v;
    ref::adam_step(w, g, m, v, t, lr, kB1, kB2, kEps, 2.0, wd);
    const auto b = adam_bounds(w0, g, m0, v0, m, v, adam_lr_t(lr, t, kB1, kB2), kB1, kB2, kEps, 2.0, wd);
    EXPECT_FP32(param->value, w, b.w);
    EXPECT_FP32(adam.first_moments()[0], m, b.m);
    EXPECT_FP32(adam.second_moments()[0], v, b.v);
    w = held(param->value);
    m = held(adam.first_moments()[0]);
    v = held(adam.second_moments()[0]);
  }
  EXPECT_EQ(adam.steps(), 4);
}

// All parameters in one table (shaders/adam_multi.comp): tensors of one to several 256-element
// blocks, their own weight decay, one without a gradient in a step (left alone, and the table
// rebuilt), gradients in new storages and then rewritten in place (the cached table).
TEST(Adam, SeveralTensorsInOneStepMatchTheReference) {
  const std::vector<Shape> shapes{{5, 3, 3, 3}, {700}, {48}, {1}};
  const std::vector<float> decay{1e-2f, 0.0f, 1e-3f, 0.0f};
  std::vector<ref::Array> w, m, v;
  std::vector<Parameter> params;
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    w.push_back(random_array(shapes[i]));
    m.emplace_back(shapes[i]);
    v.emplace_back(shapes[i]);
    params.push_back({make_var(to_device(w[i]), true, "p" + std::to_string(i)), decay[i]});
  }
  Adam adam(params, {0.9f, 0.999f, 1e-8f, 2.0f});
  for (int t = 1; t <= 5; ++t) {
    SCOPED_TRACE(detail::concat("step ", t));
    std::vector<StepBounds> bounds;
    for (std::size_t i = 0; i < shapes.size(); ++i) {
      Var p = params[i].var;
      p->has_grad = !(t == 2 && i == 1);
      if (!p->has_grad) {
        bounds.push_back({exact(w[i]), exact(m[i]), exact(v[i])});
        continue;
      }
      const auto g = random_array(shapes[i], (t + i) % 2 ? 3.0f : 0.05f);  // some clipped, some not
      if (t <= 2)
        p->grad = to_device(g);
      else
        p->grad.upload(g.to_float());
      const ref::Array w0 = w[i], m0 = m[i], v0 = v[i];
      ref::adam_step(w[i], g, m[i], v[i], t, 1e-3f, kB1, kB2, kEps, 2.0, decay[i]);
      bounds.push_back(
          adam_bounds(w0, g, m0, v0, m[i], v[i], adam_lr_t(1e-3f, t, kB1, kB2), kB1, kB2, kEps, 2.0, decay[i]));
    }
    adam.step(1e-3f);
    for (std::size_t i = 0; i < shapes.size(); ++i) {
      SCOPED_TRACE(detail::concat("tensor ", i));
      EXPECT_FP32(params[i].var->value, w[i], bounds[i].w);
      EXPECT_FP32(adam.first_moments()[i], m[i], bounds[i].m);
      EXPECT_FP32(adam.second_moments()[i], v[i], bounds[i].v);
      w[i] = held(params[i].var->value);
      m[i] = held(adam.first_moments()[i]);
      v[i] = held(adam.second_moments()[i]);
    }
  }
}

TEST(Adam, SkipsParametersWithoutGradient) {
  Var a = make_var(Tensor::from(ctx(), {2}, std::vector<float>{1, 2}), true);
  Adam adam({{a}});
  a->has_grad = false;
  adam.step(0.1f);
  EXPECT_EQ(a->value.download(), (std::vector<float>{1, 2}));
}

TEST(Sgd, StepsMatchReferenceWithMomentum) {
  const Shape s{7, 4};
  auto w = random_array(s), buf = ref::Array(s);
  Var param = make_var(to_device(w), true);
  Sgd sgd({{param, 1e-3f}}, {0.9f, 1.0f});
  // buf = momentum buf + the clipped gradient, w -= lr buf: the clipped gradient's bound (see
  // adam_bounds) and two more products.
  const double momentum = 0.9f, lr = 0.05f, wd = 1e-3f;
  for (int t = 0; t < 3; ++t) {
    SCOPED_TRACE(detail::concat("step ", t));
    const auto g = random_array(s);
    param->grad = to_device(g);
    param->has_grad = true;
    sgd.step(static_cast<float>(lr));
    const ref::Array w0 = w, buf0 = buf;
    ref::sgd_step(w, g, buf, lr, momentum, 1.0, wd);
    const ref::Array gm = clipped_magnitude(w0, g, 1.0, wd);
    const double terms = static_cast<double>(g.numel()) + 10, ulps = fp32::kSqrt + fp32::kDivide;
    Fp32Bound bb{terms + 2, ulps, ref::Array(s)}, wb{terms + 4, ulps, ref::Array(s)};
    for (std::size_t i = 0; i < w.v.size(); ++i) {
      bb.magnitude.v[i] = momentum * std::abs(buf0.v[i]) + gm.v[i];
      wb.magnitude.v[i] = std::abs(w0.v[i]) + lr * bb.magnitude.v[i];
    }
    EXPECT_FP32(param->value, w, wb);
    EXPECT_FP32(sgd.momentum_buffers()[0], buf, bb);
    w = held(param->value);
    buf = held(sgd.momentum_buffers()[0]);
  }
}

TEST(Optimizers, RejectBadSettings) {
  Var a = make_var(Tensor::zeros(ctx(), {2}), true);
  EXPECT_THROW(Adam({{a}}, {1.5f}), Error);
  Var frozen = make_var(Tensor::zeros(ctx(), {2}), false, "frozen");
  EXPECT_THROW(Adam({{frozen}}), Error);
  EXPECT_THROW(Sgd({{a, -1.0f}}), Error);
}

}  // namespace
}  // namespace kp::test
