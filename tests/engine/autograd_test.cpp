// The tape: a graph using every differentiable function, with an input reaching the loss along
// two paths (gradients must accumulate), checked against central differences of the same graph
// built from the double-precision references; and the bookkeeping rules.
#include <cmath>
#include <tuple>

#include "engine/autograd.h"
#include "engine/functional.h"
#include "tests/engine/test_util.h"

namespace kp::test {
namespace {

struct Params {
  ref::Array x, w1, gamma, beta, w2, w3, b3, target;
};

// loss = |uv - target|^2 + sum(e*e) + 0.5 * sum(spatial_mean(h))
//   h = lrelu(bn(conv(x, w1, d2))), c = concat(h, x), p = softmax(conv(c, w2, d1)),
//   uv = E_p[grid], e = E_p[conv1x1(c, w3) + b3]
double reference_loss(const Params& p) {
  const auto bn = ref::batch_norm_train(ref::conv2d(p.x, p.w1, nullptr, 2), &p.gamma, p.beta, 1e-3);
  const auto h = ref::leaky_relu(bn.y, 0.1);
  const auto c = ref::concat_channels({h, p.x});
  const auto prob = ref::spatial_softmax(ref::conv2d(c, p.w2, nullptr, 1));
  const auto uv = ref::expect_grid(prob);
  const auto e = ref::expect_map(prob, ref::conv2d(c, p.w3, &p.b3, 1));
  return ref::sum_squares(ref::axpby(uv, 1, p.target, -1)) + ref::sum(ref::mul(e, e)) +
         0.5 * ref::sum(ref::spatial_mean(h));
}

// How close the leaky ReLU's input comes to its kink, where the loss has no derivative.
double closest_to_the_kink(const Params& p) {
  const auto bn = ref::batch_norm_train(ref::conv2d(p.x, p.w1, nullptr, 2), &p.gamma, p.beta, 1e-3);
  double closest = INFINITY;
  for (double v : bn.y.v) closest = std::min(closest, std::abs(v));
  return closest;
}

TEST(Tape, GradientsOfAGraphMatchFiniteDifferences) {
  Params p;
  // A central difference that straddles the kink measures the average of two slopes: draw
  // until every pre-activation is far from 0 next to the 1e-5 steps.
  do {
    p = Params{random_array({2, 3, 6, 7}), random_array({4, 3, 3, 3}, 0.5f), random_array({4}),
               random_array({4}),          random_array({2, 7, 3, 3}, 0.5f), random_array({2, 7, 1, 1}),
               random_array({2}),          random_array({2, 2, 2})};
  } while (closest_to_the_kink(p) < 1e-3);
  Tape tape;
  auto var = [](const ref::Array& a, bool grad) { return make_var(to_device(a), grad); };
  Var x = var(p.x, true), w1 = var(p.w1, true), b3 = var(p.b3, true), gamma = var(p.gamma, true),
      beta = var(p.beta, true), w2 = var(p.w2, true), w3 = var(p.w3, true), target = var(p.target, false);
  fn::BatchNormState state{Tensor::zeros(ctx(), {4}), Tensor::full(ctx(), {4}, 1.0f), 0.9f, 1e-3f};
  Var h =
      fn::leaky_relu(tape, fn::batch_norm(tape, fn::conv2d(tape, x, w1, nullptr, 2), gamma, beta, state, true), 0.1f);
  Var c = fn::concat_channels(tape, {h, x});
  Var prob = fn::spatial_softmax(tape, fn::conv2d(tape, c, w2, nullptr, 1));
  Var uv = fn::expect_grid(tape, prob);
  Var e = fn::expect_map(tape, prob, fn::conv2d(tape, c, w3, b3, 1));
  Var loss =
      fn::add(tape, fn::add(tape, fn::sum_squares(tape, fn::sub(tape, uv, target)), fn::sum(tape, fn::mul(tape, e, e))),
              fn::scale(tape, fn::sum(tape, fn::spatial_mean(tape, h)), 0.5f));
  const std::uint64_t submits_before = ctx().stream().submits();
  tape.backward(loss);
  const float gpu_loss = loss->value.download()[0];
  EXPECT_EQ(ctx().stream().submits(), submits_before + 1) << "forward + backward must be one submit";
  EXPECT_NEAR(gpu_loss, reference_loss(p), 1e-3 * std::max(1.0, std::abs(reference_loss(p))));
  EXPECT_FALSE(target->has_grad);

  // Central differences of the reference graph at sampled entries of every parameter.
  auto check = [&](ref::Array Params::*field, const Var& v, const char* what) {
    const auto grad = v->grad.download();
    std::mt19937 rng(11);
    std::uniform_int_distribution<std::size_t> pick(0, grad.size() - 1);
    ref::Array numeric({16}), analytic({16});
    for (int s = 0; s < 16; ++s) {
      const std::size_t i = pick(rng);
      Params plus = p, minus = p;
      (plus.*field).v[i] += 1e-5;
      (minus.*field).v[i] -= 1e-5;
      numeric.v[static_cast<std::size_t>(s)] = (reference_loss(plus) - reference_loss(minus)) / 2e-5;
      analytic.v[static_cast<std::size_t>(s)] = grad[i];
    }
    EXPECT_LT(rel_l2(analytic.to_float(), numeric), 2e-3) << what;
  };
  check(&Params::x, x, "x (reaches the loss through conv and concat)");
  check(&Params::w1, w1, "w1");
  check(&Params::gamma, gamma, "gamma");
  check(&Params::beta, beta, "beta");
  check(&Params::w2, w2, "w2");
  check(&Params::w3, w3, "w3");
  check(&Params::b3, b3, "b3");
}

// The in-place activated batch norm (the training path's memory saver) against batch norm and
// leaky ReLU as two ops, whose gradients the test above checks by finite differences: same
// output, same gradients, with its output used twice. With and without gamma, training and
// running statistics.
class InPlaceBatchNorm : public ::testing::TestWithParam<std::tuple<bool, bool>> {};

TEST_P(InPlaceBatchNorm, MatchesBatchNormThenLeakyRelu) {
  const bool with_gamma = std::get<0>(GetParam()), training = std::get<1>(GetParam());
  const auto px = random_array({2, 3, 6, 7}), pw = random_array({4, 3, 3, 3}, 0.5f), pb = random_array({4});
  const auto pg = random_scales(4);  // the in-place path recovers x from y
  struct Result {
    std::vector<float> h, dx, dw, dgamma, dbeta;
  };
  const auto pm = random_array({4}, 0.3f);
  auto run = [&](bool inplace) {
    Tape tape;
    Var x = make_var(to_device(px), true), w = make_var(to_device(pw), true),
        gamma = with_gamma ? make_var(to_device(pg), true) : nullptr, beta = make_var(to_device(pb), true);
    fn::BatchNormState state{to_device(pm), Tensor::full(ctx(), {4}, 1.5f), 0.9f, 1e-3f};
    Var c = fn::conv2d(tape, x, w, nullptr, 2);
    Var h = inplace ? fn::batch_norm_leaky_relu_inplace(tape, c, gamma, beta, state, training, 0.1f)
                    : fn::leaky_relu(tape, fn::batch_norm(tape, c, gamma, beta, state, training), 0.1f);
    Var loss = fn::add(tape, fn::sum_squares(tape, h), fn::scale(tape, fn::sum(tape, fn::spatial_mean(tape, h)), 0.5f));
    tape.backward(loss);
    return Result{h->value.download(), x->grad.download(), w->grad.download(),
                  gamma ? gamma->grad.download() : std::vector<float>{}, beta->grad.download()};
  };
  const Result a = run(false), b = run(true);
  // The two paths sum in different orders, and a weight gradient that cancels to near zero
  // keeps the rounding of its large terms: the tolerance scales with the largest entry.
  auto same = [](const std::vector<float>& u, const std::vector<float>& v, const char* what) {
    ASSERT_EQ(u.size(), v.size()) << what;
    float largest = 0;
    for (float x : u) largest = std::max(largest, std::abs(x));
    for (std::size_t i = 0; i < u.size(); ++i)
      ASSERT_NEAR(u[i], v[i], 5e-5f * (1 + largest)) << what << " [" << i << "]";
  };
  same(a.h, b.h, "output");
  same(a.dx, b.dx, "dx");
  same(a.dw, b.dw, "dw");
  same(a.dgamma, b.dgamma, "dgamma");
  same(a.dbeta, b.dbeta, "dbeta");
  Tape tape;
  Var v = make_var(to_device(px), true), beta = make_var(to_device(random_array({3})), true);
  fn::BatchNormState state{Tensor::zeros(ctx(), {3}), Tensor::full(ctx(), {3}, 1.0f), 0.9f, 1e-3f};
  EXPECT_THROW(fn::batch_norm_leaky_relu_inplace(tape, v, nullptr, beta, state, training, 0.0f), Error);
}

INSTANTIATE_TEST_SUITE_P(Cases, InPlaceBatchNorm, ::testing::Combine(::testing::Bool(), ::testing::Bool()),
                         [](const auto& info) {
                           return std::string(std::get<0>(info.param) ? "gamma" : "no_gamma") +
                                  (std::get<1>(info.param) ? "_train" : "_running");
                         });

TEST(Tape, SecondBackwardPassStartsFromZero) {
  Tape tape;
  Var a = make_var(Tensor::from(ctx(), {3}, std::vector<float>{1, 2, 3}), true);
  for (int pass = 0; pass < 2; ++pass) {
    tape.clear();
    Var loss = fn::sum_squares(tape, a);  // d/da = 2a, not accumulated across passes
    tape.backward(loss);
    EXPECT_EQ(a->grad.download(), (std::vector<float>{2, 4, 6}));
  }
}

TEST(Tape, BackwardFreesEachIntermediateOnceItIsDone) {
  // A chain of k leaky ReLUs saves k inputs for its backward. Popping each node after its backward
  // frees its input's value and its output's gradient, so the backward pass never holds more
  // than a few gradients at once (without that it would hold all k of them on top).
  ctx().flush();
  const std::int64_t n = 1 << 20;  // 4 MiB per tensor
  const int k = 10;
  Var x = make_var(Tensor::from(ctx(), {n}, random_values(n)), true);
  ctx().flush();
  ctx().reset_peak_memory();
  const auto base = ctx().memory_stats().in_use;
  Tape tape;
  Var y = x;
  for (int i = 0; i < k; ++i) y = fn::leaky_relu(tape, y, 0.5f);
  Var loss = fn::sum_squares(tape, y);
  y.reset();
  tape.backward(loss);
  EXPECT_EQ(tape.size(), 0u);
  const auto grad = x->grad.download();
  const auto peak = ctx().memory_stats().peak - base;
  EXPECT_LE(peak, static_cast<std::uint64_t>(k + 4) * 4u * (1u << 20)) << "peak " << peak / (1 << 20) << " MiB";
  const auto xv = x->value.download();
  for (std::int64_t j = 0; j < n; j += 4099) {  // d/dx sum((f^k x)^2) = 2 f^k(x) s^k, s = 1 or 0.5
    const float s = xv[j] > 0 ? 1.0f : std::pow(0.5f, k);
    EXPECT_NEAR(grad[j], 2.0f * xv[j] * s * s, 1e-5f * std::abs(xv[j]) + 1e-30f) << j;
  }
  EXPECT_THROW(tape.backward(loss), Error);  // consumed: the forward must run again
}

TEST(Tape, InferenceRecordsNothing) {
  Tape tape;
  tape.set_enabled(false);
  Var a = make_var(Tensor::from(ctx(), {2}, std::vector<float>{1, 2}), true);
  Var y = fn::sum_squares(tape, a);
  EXPECT_EQ(tape.size(), 0u);
  EXPECT_FALSE(y->requires_grad);
  EXPECT_EQ(y->value.download()[0], 5.0f);
}

TEST(Tape, BackwardRejectsNonScalarLossAndConstants) {
  Tape tape;
  Var a = make_var(Tensor::from(ctx(), {2}, std::vector<float>{1, 2}), true);
  Var y = fn::scale(tape, a, 2.0f);
  EXPECT_THROW(
      {
        try {
          tape.backward(y);
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("one element"), std::string::npos) << e.what();
          throw;
        }
      },
      Error);
  Var c = make_var(Tensor::from(ctx(), {1}, std::vector<float>{1}), false);
  EXPECT_THROW(tape.backward(c), Error);
}

}  // namespace
}  // namespace kp::test
