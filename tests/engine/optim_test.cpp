// Adam and SGD device kernels against the reference, over several steps, with clipping by norm
// and weight decay.
#include "engine/optim.h"

#include "tests/engine/test_util.h"

namespace kp::test {
namespace {

TEST(Adam, StepsMatchReferenceWithClipAndWeightDecay) {
  const Shape s{5, 3, 3, 3};
  auto w = random_array(s), m = ref::Array(s), v = ref::Array(s);
  Var param = make_var(to_device(w), true, "w");
  AdamOptions opt{0.9f, 0.999f, 1e-8f, 2.0f};
  Adam adam({{param, 1e-2f}}, opt);
  for (int t = 1; t <= 4; ++t) {
    const auto g = random_array(s, t % 2 ? 3.0f : 0.05f);  // one step clipped, one not
    param->grad = to_device(g);
    param->has_grad = true;
    adam.step(1e-3f * static_cast<float>(t));
    ref::adam_step(w, g, m, v, t, 1e-3 * t, 0.9, 0.999, 1e-8, 2.0, 1e-2);
  }
  EXPECT_CLOSE(param->value, w);
  EXPECT_CLOSE(adam.first_moments()[0], m);
  EXPECT_CLOSE(adam.second_moments()[0], v);
  EXPECT_EQ(adam.steps(), 4);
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
  for (int t = 0; t < 3; ++t) {
    const auto g = random_array(s);
    param->grad = to_device(g);
    param->has_grad = true;
    sgd.step(0.05f);
    ref::sgd_step(w, g, buf, 0.05, 0.9, 1.0, 1e-3);
  }
  EXPECT_CLOSE(param->value, w);
  EXPECT_CLOSE(sgd.momentum_buffers()[0], buf);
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
