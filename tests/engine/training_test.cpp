// End to end on the engine: a small dilated CNN with batch norm and an integral head learns to
// locate a blob in a fixed synthetic batch; its loss must fall at least 100-fold within a bounded
// number of Adam steps, each step recorded and submitted once.
#include <cmath>
#include <random>

#include "engine/layers.h"
#include "engine/optim.h"
#include "tests/engine/test_util.h"

namespace kp::test {
namespace {

TEST(Training, SmallDilatedCnnWithIntegralHeadLearns) {
  const std::int64_t n = 4, h = 24, w = 32;
  std::mt19937 rng(3);
  // Each image: a Gaussian blob at a random place on noise; the target is its centre (u, v).
  std::vector<float> images(static_cast<std::size_t>(n * 6 * h * w)), targets(static_cast<std::size_t>(n * 2));
  std::uniform_real_distribution<float> cu(6.0f, w - 7.0f), cv(5.0f, h - 6.0f), noise(-0.1f, 0.1f);
  for (std::int64_t b = 0; b < n; ++b) {
    const float u = cu(rng), v = cv(rng);
    targets[static_cast<std::size_t>(2 * b)] = u;
    targets[static_cast<std::size_t>(2 * b + 1)] = v;
    for (std::int64_t c = 0; c < 6; ++c)
      for (std::int64_t y = 0; y < h; ++y)
        for (std::int64_t x = 0; x < w; ++x) {
          const float du = static_cast<float>(x) - u + (c >= 3 ? 2.0f : 0.0f), dv = static_cast<float>(y) - v;
          images[static_cast<std::size_t>(((b * 6 + c) * h + y) * w + x)] =
              std::exp(-(du * du + dv * dv) / 8.0f) + noise(rng);
        }
  }
  Var input = make_var(Tensor::from(ctx(), {n, 6, h, w}, images));
  Var target = make_var(Tensor::from(ctx(), {n, 1, 2}, targets));

  std::vector<nn::Conv2d> convs;
  std::vector<nn::BatchNorm2d> norms;
  const int dilations[] = {1, 2, 4};
  std::int64_t cin = 6;
  for (int i = 0; i < 3; ++i) {
    convs.emplace_back(ctx(), "conv" + std::to_string(i), cin, 8, 3, dilations[i], false, rng);
    norms.emplace_back(ctx(), "bn" + std::to_string(i), 8, false, 0.99f, 1e-8f);
    cin = 8;
  }
  nn::Conv2d head(ctx(), "head", 8, 1, 3, 1, true, rng);
  std::vector<Parameter> params{{head.weight}, {head.bias}};
  for (auto& c : convs) params.push_back({c.weight, 1e-5f});
  for (auto& b : norms) params.push_back({b.beta});
  Adam adam(params, {0.9f, 0.999f, 1e-8f, 5.0f});

  auto step = [&](bool train) {
    Tape tape;
    Var x = input;
    for (int i = 0; i < 3; ++i) x = fn::leaky_relu(tape, norms[i].forward(tape, convs[i].forward(tape, x), true), 0.1f);
    Var uv = fn::expect_grid(tape, fn::spatial_softmax(tape, head.forward(tape, x)));
    Var loss = fn::scale(tape, fn::sum_squares(tape, fn::sub(tape, uv, target)), 1.0f / n);
    if (train) {
      tape.backward(loss);
      adam.step(0.01f);
    }
    return loss->value.download()[0];
  };

  const float initial = step(false);
  float loss = initial;
  int steps = 0;
  const std::uint64_t submits = ctx().stream().submits();
  while (steps < 400 && loss > initial / 100.0f) {
    loss = step(true);
    ++steps;
  }
  EXPECT_EQ(ctx().stream().submits() - submits, static_cast<std::uint64_t>(steps)) << "one submit per training step";
  EXPECT_LE(loss, initial / 100.0f) << "initial loss " << initial << ", after " << steps << " steps " << loss;
  std::printf("loss %.4f -> %.6f in %d steps\n", initial, loss, steps);
}

}  // namespace
}  // namespace kp::test
