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
    for (std::size_t i = 0; i < shapes.size(); ++i) {
      Var p = params[i].var;
      p->has_grad = !(t == 2 && i == 1);
      if (!p->has_grad) continue;
      const auto g = random_array(shapes[i], (t + i) % 2 ? 3.0f : 0.05f);  // some clipped, some not
      if (t <= 2)
        p->grad = to_device(g);
      else
        p->grad.upload(g.to_float());
      ref::adam_step(w[i], g, m[i], v[i], t, 1e-3, 0.9, 0.999, 1e-8, 2.0, decay[i]);
    }
    adam.step(1e-3f);
  }
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    EXPECT_CLOSE(params[i].var->value, w[i]);
    EXPECT_CLOSE(adam.first_moments()[i], m[i]);
    EXPECT_CLOSE(adam.second_moments()[i], v[i]);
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
