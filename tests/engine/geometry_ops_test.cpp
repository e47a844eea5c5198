// The ops the KeyPose losses are built from: point projection, row minimum, per-channel affine,
// and the shape functions (tile, slice, reshape, row sums): GPU against the reference and
// gradients against finite differences.
#include "engine/functional.h"
#include "engine/ops/batchnorm.h"
#include "engine/ops/gather.h"
#include "engine/ops/points.h"
#include "engine/ops/reduce.h"
#include "tests/engine/test_util.h"

namespace kp::test {
namespace {

// Maps that keep h3 well away from zero (as camera projections of points in front do).
ref::Array random_maps(std::int64_t b, std::int64_t v) {
  auto m = random_array({b, v, 4, 4}, 0.3f);
  for (std::int64_t i = 0; i < b * v; ++i) {
    m.v[static_cast<std::size_t>(i * 16 + 15)] = 3.0;
    m.v[static_cast<std::size_t>(i * 16 + 0)] += 1.0;
    m.v[static_cast<std::size_t>(i * 16 + 5)] += 1.0;
  }
  return float_exact(std::move(m));
}

TEST(ProjectPoints, MatchesReferenceAndFiniteDifferences) {
  for (auto [b, v, k] : {std::tuple{1, 1, 1}, std::tuple{3, 5, 2}, std::tuple{32, 5, 4}}) {
    const auto m = random_maps(b, v), x = random_array({b, k, 3}, 0.5f), g = random_array({b, v, k, 2});
    const Tensor tm = to_device(m), tx = to_device(x);
    EXPECT_FP32(ops::project_points(tm, tx), ref::project_points(m, x), project_points_bound(m, x));
    Tensor dx = poisoned(x.shape);
    ops::project_points_backward(tm, tx, to_device(g), {dx});
    const auto rdx = ref::project_points_backward(m, x, g);
    EXPECT_FP32(dx, rdx, project_points_backward_bound(m, x, g));
    EXPECT_LT(gradient_error([&](const ref::Array& p) { return ref::project_points(m, p); }, x, g, rdx), 1e-6);
  }
}

TEST(RowMin, MatchesReferenceAndRoutesTheGradient) {
  const auto x = random_array({37, 4}), g = random_array({37});
  const Tensor tx = to_device(x);
  const ops::RowMin m = ops::row_min(tx);
  const auto mins = ref::row_min(x);
  EXPECT_FP32(m.value, mins, exact(mins));
  Tensor dx = poisoned(x.shape);
  ops::row_min_backward(m, to_device(g), {dx});
  const auto rdx = ref::row_min_backward(x, g);
  EXPECT_FP32(dx, rdx, exact(rdx));
  EXPECT_LT(gradient_error([](const ref::Array& p) { return ref::row_min(p); }, x, g, rdx), 1e-6);
}

// The points of a depth image's crop at their pixels: random indices with many repeats (a small
// map, more points than pixels, and one sample whose points all share one pixel), padding points
// outside the map; the backward into a poisoned dx (every pixel written, 0 where no point is)
// and accumulated onto a gradient already there.
TEST(GatherPixels, RepeatedPixelsSumTheirPointsAndOthersGetNothing) {
  std::mt19937_64& rng = test_rng();
  const Shape xs{3, 4, 5, 7};
  const std::int64_t points = 60, l = 35;
  std::vector<int> idx;
  for (std::int64_t s = 0; s < 3; ++s)
    for (std::int64_t p = 0; p < points; ++p)
      idx.push_back(s == 1 ? 17 : std::uniform_int_distribution<int>(-2, static_cast<int>(l) + 1)(rng));
  const auto x = random_array(xs), dy = random_array({3, 4, 1, points}), prior = random_array(xs);
  const Tensor tidx = Tensor::from_ints(ctx(), {3, points}, idx);
  const auto y = ref::gather_pixels(x, idx, points);
  EXPECT_FP32(ops::gather_pixels(to_device(x), tidx), y, exact(y));
  const auto rdx = ref::gather_pixels_backward(idx, dy, xs);
  Tensor dx = poisoned(xs);
  ops::gather_pixels_backward(tidx, to_device(dy), {dx});
  EXPECT_FP32(dx, rdx, sums(static_cast<double>(points), ref::gather_pixels_backward(idx, abs(dy), xs)));
  Tensor acc = to_device(prior);
  ops::gather_pixels_backward(tidx, to_device(dy), {acc, true});
  const auto want = ref::axpby(prior, 1, rdx, 1);
  EXPECT_FP32(acc, want, sums(static_cast<double>(points + 1), ref::axpby(abs(prior), 1, abs(rdx), 1)));
  EXPECT_LT(gradient_error([&](const ref::Array& p) { return ref::gather_pixels(p, idx, points); }, x, dy, rdx), 1e-6);
  EXPECT_THROW(ops::gather_pixels(to_device(x), Tensor::from_ints(ctx(), {2, points}, std::vector<int>(120))), Error);
  EXPECT_THROW(ops::gather_pixels(to_device(x), to_device(random_array({3, points}))), Error) << "float indices";
}

TEST(ChannelAffine, MatchesReference) {
  const auto x = random_array({3, 4, 5, 7}), s = random_array({4}), b = random_array({4}), dy = random_array(x.shape);
  EXPECT_FP32(ops::channel_affine(to_device(x), to_device(s), to_device(b)), ref::channel_affine(x, s, b),
              sums(2, ref::channel_affine(abs(x), abs(s), abs(b))));
  Tensor dx = poisoned(x.shape);
  ops::channel_affine_backward(to_device(dy), to_device(s), {dx});
  const ref::Array zero({4});
  const auto back = ref::channel_affine(dy, s, zero);
  EXPECT_FP32(dx, back, rounded(back));
  EXPECT_LT(gradient_error([&](const ref::Array& p) { return ref::channel_affine(p, s, b); }, x, dy,
                           ref::channel_affine(dy, s, zero)),
            1e-6);
}

// The shape functions on the tape: y = sum_squares(w * f(x)) for fixed random w, checked against
// central differences of the same composition on the host.
TEST(ShapeFunctions, GradientsThroughTheTape) {
  const auto x = random_array({2, 6, 3, 2});
  Tape tape;
  Var vx = make_var(to_device(x), true);
  Var s = fn::slice_channels(tape, vx, 1, 3);  // [2, 3, 3, 2]
  Var r = fn::reshape(tape, s, {2, 18});       // [2, 18]
  Var t = fn::tile(tape, r, 3);                // [2, 3, 18]
  Var a = fn::channel_affine(tape, fn::reshape(tape, t, {6, 18, 1, 1}), std::vector<float>(18, 2.0f),
                             std::vector<float>(18, 0.5f));  // 2x + 0.5
  Var rs = fn::row_sum(tape, fn::mul(tape, a, a), 18);       // [6]
  Var loss = fn::sum(tape, fn::row_min(tape, fn::reshape(tape, rs, {2, 3})));
  tape.backward(loss);
  auto host = [&](const ref::Array& in) {
    double total = 0;
    for (int n = 0; n < 2; ++n) {
      double row = 0;
      for (int c = 1; c < 4; ++c)
        for (int i = 0; i < 6; ++i) {
          const double v = 2 * in.v[static_cast<std::size_t>(n * 36 + c * 6 + i)] + 0.5;
          row += v * v;
        }
      total += row;  // the three tiled copies are equal: their minimum is the row
    }
    return total;
  };
  EXPECT_NEAR(loss->value.download()[0], host(x), 1e-3 * host(x));
  const auto grad = vx->grad.download();
  for (std::size_t i = 0; i < x.v.size(); ++i) {
    ref::Array p = x, m = x;
    p.v[i] += 1e-6;
    m.v[i] -= 1e-6;
    EXPECT_NEAR(grad[i], (host(p) - host(m)) / 2e-6, 1e-3) << "element " << i;
  }
}

// Tiling single values (the RGB-D baseline's global feature at every point): each value repeated,
// its gradient the sum of its copies' (a broadcast and a row sum instead of a copy per copy).
TEST(ShapeFunctions, TilingSingleValuesRepeatsThemAndSumsTheirGradients) {
  const auto x = random_array({7, 1});
  const auto dy = random_array({7, 300, 1});
  Tape tape;
  Var vx = make_var(to_device(x), true);
  Var t = fn::tile(tape, vx, 300);
  ASSERT_EQ(t->value.shape(), (Shape{7, 300, 1}));
  const auto y = t->value.download();
  for (std::size_t i = 0; i < y.size(); ++i) ASSERT_EQ(y[i], static_cast<float>(x.v[i / 300])) << i;
  tape.backward(fn::sum(tape, fn::mul(tape, t, make_var(to_device(dy)))));
  const auto g = vx->grad.download();
  for (std::size_t r = 0; r < 7; ++r) {
    double want = 0, scale = 0;
    for (std::size_t c = 0; c < 300; ++c) want += dy.v[r * 300 + c], scale += std::abs(dy.v[r * 300 + c]);
    EXPECT_NEAR(g[r], want, 1e-5 * scale) << r;
  }
}

}  // namespace
}  // namespace kp::test
