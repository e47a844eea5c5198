// The op table, in the spirit of ggml's test-backend-ops: one row per differentiable function
// (its input shapes for a random base shape, the call through the tape, the CPU reference of the
// forward). Every row runs on several random shapes drawn afresh: the forward on the device
// against the reference, then the tape's backward (the device's backward kernels) against
// central differences of the reference. Outputs start as NaN (the test context poisons new
// tensors), so a kernel that skips elements or a workgroup fails its row; a gradient with a NaN
// or inf anywhere fails it too (mutation: the last 256 entries, or half, of every gradient set
// to NaN fails all 54 rows; it passed them when only 60 sampled entries were looked at through
// std::max). Shapes and values come from the test's seed, printed on failure.
#include <functional>
#include <string>

#include "engine/functional.h"
#include "tests/engine/test_util.h"

namespace kp::test {
namespace {

using Arrays = std::vector<ref::Array>;

struct OpRow {
  std::string name;
  // The inputs' shapes for a random base shape [n, c, h, w].
  std::function<std::vector<Shape>(const Shape&)> inputs;
  std::function<Var(Tape&, const std::vector<Var>&)> device;
  std::function<ref::Array(const Arrays&)> reference;
  std::function<Fp32Bound(const Arrays&)> bound;  // the forward's fp32 bound (fp32_bound.h)
  float scale = 1.0f;                             // of the random inputs (logits want a wider spread)
  bool away_from_zero = false;                    // inputs kept off a kink at zero (finite differences straddle it)
};

std::vector<Shape> same(const Shape& s, int count) { return std::vector<Shape>(static_cast<std::size_t>(count), s); }

// Per-channel constants for channel_affine, from the channel count.
std::vector<float> ramp(std::int64_t c, float start, float step) {
  std::vector<float> v;
  for (std::int64_t i = 0; i < c; ++i) v.push_back(start + step * static_cast<float>(i));
  return v;
}

constexpr float kBatchNormEps = 1e-5f;

ref::Array as_array(const std::vector<float>& v) { return ref::Array::from({static_cast<std::int64_t>(v.size())}, v); }

// A projection map per sample and view that keeps the homogeneous w well away from zero.
ref::Array projection_maps(std::int64_t n) {
  ref::Array m({n, 2, 4, 4});
  for (std::int64_t i = 0; i < n * 2; ++i)
    for (int e = 0; e < 16; ++e)
      m.v[static_cast<std::size_t>(i * 16 + e)] =
          (e % 5 == 0 ? 1.0 : 0.1 * ((e * 7 + i) % 5 - 2)) + (e == 15 ? 2.0 : 0.0);
  return float_exact(std::move(m));
}

double plane(const ref::Array& a) { return static_cast<double>(a.dim(2) * a.dim(3)); }

// Pixel indices for gather_pixels on maps of `shape`: more points than pixels (so pixels repeat)
// and indices one before and one past the map (padding points that gather 0).
constexpr std::int64_t kExtraPoints = 3;
std::vector<int> gather_indices(const Shape& shape) {
  const std::int64_t l = shape[2] * shape[3], points = l + kExtraPoints;
  std::vector<int> idx;
  for (std::int64_t s = 0; s < shape[0]; ++s)
    for (std::int64_t p = 0; p < points; ++p) idx.push_back(static_cast<int>((p * 7 + s * 5) % (l + 2)) - 1);
  return idx;
}
Tensor gather_index_tensor(const Shape& shape) {
  const std::vector<int> idx = gather_indices(shape);
  return Tensor::from_ints(ctx(), {shape[0], shape[2] * shape[3] + kExtraPoints}, idx);
}

const std::vector<OpRow>& rows() {
  static const std::vector<OpRow> r = {
      {"add", [](const Shape& s) { return same(s, 2); }, [](Tape& t, const auto& v) { return fn::add(t, v[0], v[1]); },
       [](const Arrays& a) { return ref::axpby(a[0], 1, a[1], 1); },
       [](const Arrays& a) { return sums(2, ref::axpby(abs(a[0]), 1, abs(a[1]), 1)); }},
      {"sub", [](const Shape& s) { return same(s, 2); }, [](Tape& t, const auto& v) { return fn::sub(t, v[0], v[1]); },
       [](const Arrays& a) { return ref::axpby(a[0], 1, a[1], -1); },
       [](const Arrays& a) { return sums(2, ref::axpby(abs(a[0]), 1, abs(a[1]), 1)); }},
      {"mul", [](const Shape& s) { return same(s, 2); }, [](Tape& t, const auto& v) { return fn::mul(t, v[0], v[1]); },
       [](const Arrays& a) { return ref::mul(a[0], a[1]); },
       [](const Arrays& a) { return rounded(ref::mul(a[0], a[1])); }},
      {"scale", [](const Shape& s) { return same(s, 1); },
       [](Tape& t, const auto& v) { return fn::scale(t, v[0], -2.5f); },
       [](const Arrays& a) { return ref::axpby(a[0], -2.5, a[0], 0); },
       [](const Arrays& a) { return rounded(ref::axpby(a[0], -2.5, a[0], 0)); }},
      {"leaky_relu", [](const Shape& s) { return same(s, 1); },
       [](Tape& t, const auto& v) { return fn::leaky_relu(t, v[0], 0.1f); },
       [](const Arrays& a) { return ref::leaky_relu(a[0], 0.1); },
       [](const Arrays& a) { return rounded(ref::leaky_relu(a[0], 0.1), 2); }, 1.0f, true},
      {"sum", [](const Shape& s) { return same(s, 1); }, [](Tape& t, const auto& v) { return fn::sum(t, v[0]); },
       [](const Arrays& a) { return ref::Array({1}, ref::sum(a[0])); },
       [](const Arrays& a) { return sums(static_cast<double>(a[0].numel()), ref::Array({1}, ref::sum(abs(a[0])))); }},
      {"sum_squares", [](const Shape& s) { return same(s, 1); },
       [](Tape& t, const auto& v) { return fn::sum_squares(t, v[0]); },
       [](const Arrays& a) { return ref::Array({1}, ref::sum_squares(a[0])); },
       [](const Arrays& a) {
         return sums(static_cast<double>(a[0].numel()) + 1, ref::Array({1}, ref::sum_squares(a[0])));
       }},
      {"spatial_mean", [](const Shape& s) { return same(s, 1); },
       [](Tape& t, const auto& v) { return fn::spatial_mean(t, v[0]); },
       [](const Arrays& a) { return ref::spatial_mean(a[0]); },
       [](const Arrays& a) { return sums(plane(a[0]) + 1, ref::spatial_mean(abs(a[0])), fp32::kDivide); }},
      {"spatial_softmax", [](const Shape& s) { return same(s, 1); },
       [](Tape& t, const auto& v) { return fn::spatial_softmax(t, v[0]); },
       [](const Arrays& a) { return ref::spatial_softmax(a[0]); },
       [](const Arrays& a) { return spatial_softmax_bound(a[0]); }, 3.0f},
      {"expect_grid", [](const Shape& s) { return same(s, 1); },
       [](Tape& t, const auto& v) { return fn::expect_grid(t, v[0]); },
       [](const Arrays& a) { return ref::expect_grid(a[0]); },
       [](const Arrays& a) { return sums(plane(a[0]), ref::expect_grid(abs(a[0]))); }},
      {"expect_map", [](const Shape& s) { return same(s, 2); },
       [](Tape& t, const auto& v) { return fn::expect_map(t, v[0], v[1]); },
       [](const Arrays& a) { return ref::expect_map(a[0], a[1]); },
       [](const Arrays& a) { return sums(plane(a[0]), ref::expect_map(abs(a[0]), abs(a[1]))); }},
      {"concat_channels",
       [](const Shape& s) {
         return std::vector<Shape>{s, {s[0], 3, s[2], s[3]}};
       },
       [](Tape& t, const auto& v) {
         return fn::concat_channels(t, {v[0], v[1]});
       },
       [](const Arrays& a) {
         return ref::concat_channels({a[0], a[1]});
       },
       [](const Arrays& a) {
         return exact(ref::concat_channels({a[0], a[1]}));
       }},
      {"crop_spatial", [](const Shape& s) { return same(s, 1); },
       [](Tape& t, const auto& v) {
         const Shape& s = v[0]->value.shape();
         return fn::crop_spatial(t, v[0], {s[2] / 3, s[3] / 4, s[2] - s[2] / 3, std::max<std::int64_t>(1, s[3] / 2)});
       },
       [](const Arrays& a) {
         const Shape& s = a[0].shape;
         return ref::crop_spatial(a[0], s[2] / 3, s[3] / 4, s[2] - s[2] / 3, std::max<std::int64_t>(1, s[3] / 2));
       },
       [](const Arrays& a) {
         const Shape& s = a[0].shape;
         return exact(
             ref::crop_spatial(a[0], s[2] / 3, s[3] / 4, s[2] - s[2] / 3, std::max<std::int64_t>(1, s[3] / 2)));
       }},
      {"channel_affine", [](const Shape& s) { return same(s, 1); },
       [](Tape& t, const auto& v) {
         const std::int64_t c = v[0]->value.dim(1);
         return fn::channel_affine(t, v[0], ramp(c, 0.5f, 0.25f), ramp(c, -1.0f, 0.5f));
       },
       [](const Arrays& a) {
         const std::int64_t c = a[0].dim(1);
         return ref::channel_affine(a[0], as_array(ramp(c, 0.5f, 0.25f)), as_array(ramp(c, -1.0f, 0.5f)));
       },
       [](const Arrays& a) {
         const std::int64_t c = a[0].dim(1);
         return sums(2, ref::channel_affine(abs(a[0]), abs(as_array(ramp(c, 0.5f, 0.25f))),
                                            abs(as_array(ramp(c, -1.0f, 0.5f)))));
       }},
      {"row_min",
       [](const Shape& s) {
         return std::vector<Shape>{{s[0] * s[2], s[1] + 1}};
       },
       [](Tape& t, const auto& v) { return fn::row_min(t, v[0]); }, [](const Arrays& a) { return ref::row_min(a[0]); },
       [](const Arrays& a) { return exact(ref::row_min(a[0])); }},
      {"gather_pixels", [](const Shape& s) { return same(s, 1); },
       [](Tape& t, const auto& v) { return fn::gather_pixels(t, v[0], gather_index_tensor(v[0]->value.shape())); },
       [](const Arrays& a) {
         return ref::gather_pixels(a[0], gather_indices(a[0].shape), a[0].dim(2) * a[0].dim(3) + kExtraPoints);
       },
       [](const Arrays& a) {
         return exact(ref::gather_pixels(a[0], gather_indices(a[0].shape), a[0].dim(2) * a[0].dim(3) + kExtraPoints));
       }},
      {"project_points",
       [](const Shape& s) {
         return std::vector<Shape>{{s[0], s[1], 3}};
       },
       [](Tape& t, const auto& v) {
         return fn::project_points(t, to_device(projection_maps(v[0]->value.dim(0))), v[0]);
       },
       [](const Arrays& a) { return ref::project_points(projection_maps(a[0].dim(0)), a[0]); },
       [](const Arrays& a) { return project_points_bound(projection_maps(a[0].dim(0)), a[0]); }, 0.5f},
      {"conv2d_3x3_d2",
       [](const Shape& s) {
         return std::vector<Shape>{s, {4, s[1], 3, 3}, {4}};
       },
       [](Tape& t, const auto& v) { return fn::conv2d(t, v[0], v[1], v[2], 2); },
       [](const Arrays& a) { return ref::conv2d(a[0], a[1], &a[2], 2); },
       [](const Arrays& a) { return conv2d_bound(a[0], a[1], &a[2], 2); }},
      {"conv2d_1x1",
       [](const Shape& s) {
         return std::vector<Shape>{s, {5, s[1], 1, 1}};
       },
       [](Tape& t, const auto& v) { return fn::conv2d(t, v[0], v[1], Var(), 1); },
       [](const Arrays& a) { return ref::conv2d(a[0], a[1], nullptr, 1); },
       [](const Arrays& a) { return conv2d_bound(a[0], a[1], nullptr, 1); }},
      {"batch_norm_train",
       [](const Shape& s) {
         return std::vector<Shape>{s, {s[1]}, {s[1]}};
       },
       [](Tape& t, const auto& v) {
         const std::int64_t c = v[0]->value.dim(1);
         fn::BatchNormState state{Tensor::zeros(ctx(), {c}), Tensor::full(ctx(), {c}, 1.0f), 0.9f, kBatchNormEps};
         return fn::batch_norm(t, v[0], v[1], v[2], state, true);  // (running statistics not checked here)
       },
       [](const Arrays& a) { return ref::batch_norm_train(a[0], &a[1], a[2], kBatchNormEps).y; },
       [](const Arrays& a) { return batch_norm_train_bounds(a[0], &a[1], a[2], kBatchNormEps, a[0]).y; }},
  };
  return r;
}

// A random base shape: odd sizes included, enough pixels for batch statistics; `large` spans
// several workgroups of every kernel (a kernel that drops its last workgroup fails there).
Shape random_shape(std::mt19937_64& rng, bool large) {
  auto pick = [&](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); };
  if (large) return {pick(2, 3), pick(2, 5), pick(16, 33), pick(16, 41)};
  return {pick(1, 3), pick(1, 5), pick(2, 11), pick(2, 13)};
}

class OpTable : public ::testing::TestWithParam<std::tuple<std::size_t, int>> {};

TEST_P(OpTable, DeviceMatchesTheReferenceForwardAndBackward) {
  const OpRow& row = rows()[std::get<0>(GetParam())];
  const Shape base = random_shape(test_rng(), std::get<1>(GetParam()) == 2);
  SCOPED_TRACE(row.name + " on base shape " + base.str() + ", seed " + std::to_string(test_seed()) +
               " (replay: KEYPOSE_TEST_SEED and --gtest_filter as printed below)");
  Arrays x;
  for (const Shape& s : row.inputs(base)) {
    ref::Array a = random_array(s, row.scale);
    if (row.away_from_zero)
      for (auto& e : a.v) e = e < 0 ? e - 0.05 : e + 0.05;
    x.push_back(float_exact(std::move(a)));
  }
  Tape tape;
  std::vector<Var> vars;
  for (const auto& a : x) vars.push_back(make_var(to_device(a), true));
  const Var y = row.device(tape, vars);
  const ref::Array want = row.reference(x);
  ASSERT_EQ(y->value.shape(), want.shape) << "output shape";
  EXPECT_FP32(y->value, want, row.bound(x));

  // L = sum(dy * f(x)): the tape's gradients against central differences of the reference.
  const ref::Array dy = random_array(want.shape);
  tape.backward(fn::sum(tape, fn::mul(tape, y, make_var(to_device(dy)))));
  for (std::size_t i = 0; i < x.size(); ++i) {
    ASSERT_TRUE(vars[i]->has_grad) << "input " << i << " got no gradient";
    const ref::Array analytic = ref::Array::from(x[i].shape, vars[i]->grad.download());
    const double err = gradient_error(
        [&](const ref::Array& xi) {
          Arrays moved = x;
          moved[i] = xi;
          return row.reference(moved);
        },
        x[i], dy, analytic);
    // The tape's wiring, where a wrong gradient is off by O(1): the backward kernels' own fp32
    // bounds are checked in their tests (conv2d_test, batchnorm_test, pointwise_test, ...).
    EXPECT_LT(err, 2e-3) << "gradient of input " << i;
  }
}

// Three fresh random shapes per row, the last one large.
INSTANTIATE_TEST_SUITE_P(Rows, OpTable,
                         ::testing::Combine(::testing::Range<std::size_t>(0, rows().size()), ::testing::Range(0, 3)),
                         [](const auto& info) {
                           return rows()[std::get<0>(info.param)].name + "_" + std::to_string(std::get<1>(info.param));
                         });

}  // namespace
}  // namespace kp::test
