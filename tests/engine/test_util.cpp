#include "tests/engine/test_util.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

namespace kp::test {

Context& ctx() {
  // Every tensor an op allocates starts as NaN, so unwritten elements fail the comparisons.
  // engine_tests_32bit builds the same tests without shaderInt64: the kernels of such devices.
#ifdef KEYPOSE_TEST_WITHOUT_INT64
  constexpr bool without_int64 = true;
#else
  constexpr bool without_int64 = false;
#endif
  static std::unique_ptr<Context> c =
      std::make_unique<Context>(ContextOptions{.poison_new_tensors = true, .without_int64 = without_int64});
  return *c;
}

namespace {

// The run's base seed: $KEYPOSE_TEST_SEED, or a fresh one. Every test reseeds the shared
// generator from it and the test's name, so one failing test replays alone with the seed and
// --gtest_filter that its failure prints.
std::uint64_t base_seed() {
  static const std::uint64_t s = [] {
    const char* e = std::getenv("KEYPOSE_TEST_SEED");
    return e && *e ? std::strtoull(e, nullptr, 10)
                   : (std::uint64_t{std::random_device{}()} << 32) ^ std::random_device{}();
  }();
  return s;
}

std::mt19937_64& rng() {
  static std::mt19937_64 r(base_seed());
  return r;
}

std::uint64_t seed_of(const ::testing::TestInfo& t) {
  return base_seed() ^ std::hash<std::string>{}(std::string(t.test_suite_name()) + "." + t.name());
}

class SeedPerTest : public ::testing::EmptyTestEventListener {
  void OnTestStart(const ::testing::TestInfo& t) override { rng().seed(seed_of(t)); }
  void OnTestEnd(const ::testing::TestInfo& t) override {
    if (t.result() && t.result()->Failed())
      std::printf("[  SEED    ] replay: KEYPOSE_TEST_SEED=%llu --gtest_filter='%s.%s'\n",
                  static_cast<unsigned long long>(base_seed()), t.test_suite_name(), t.name());
  }
};
const bool kSeedListener = [] {
  ::testing::UnitTest::GetInstance()->listeners().Append(new SeedPerTest);
  return true;
}();

}  // namespace

std::uint64_t test_seed() {
  const ::testing::TestInfo* t = ::testing::UnitTest::GetInstance()->current_test_info();
  return t ? seed_of(*t) : base_seed();
}

std::mt19937_64& test_rng() { return rng(); }

std::vector<float> random_values(std::int64_t n, float scale) {
  std::normal_distribution<float> d(0.0f, scale);
  std::vector<float> v(static_cast<std::size_t>(n));
  for (auto& x : v) x = d(rng());
  return v;
}

ref::Array random_array(const Shape& s, float scale) { return ref::Array::from(s, random_values(s.numel(), scale)); }

ref::Array random_scales(std::int64_t channels) {
  auto g = random_array({channels});
  for (auto& v : g.v) v = std::copysign(0.5 + std::abs(v), v);
  return g;
}

Tensor to_device(const ref::Array& a) { return Tensor::from(ctx(), a.shape, a.to_float()); }

Tensor poisoned(const Shape& s) {
  Tensor t = Tensor::empty(ctx(), s);
  t.poison();
  return t;
}

double rel_l2(const std::vector<float>& gpu, const ref::Array& ref) {
  if (gpu.size() != ref.v.size()) return INFINITY;
  double num = 0, den = 0;
  for (std::size_t i = 0; i < gpu.size(); ++i) {
    if (std::isnan(gpu[i])) return NAN;
    const double d = gpu[i] - ref.v[i];
    num += d * d;
    den += ref.v[i] * ref.v[i];
  }
  if (den == 0) {
    for (float g : gpu) den += static_cast<double>(g) * g;
    return std::sqrt(den);
  }
  return std::sqrt(num / den);
}

double rel_l2(const Tensor& gpu, const ref::Array& ref) { return rel_l2(gpu.download(), ref); }

double gradient_error(const std::function<ref::Array(const ref::Array&)>& f, const ref::Array& x, const ref::Array& dy,
                      const ref::Array& analytic, int samples) {
  // Every analytic entry must be finite: a NaN or inf anywhere fails, sampled or not (std::max
  // would drop a NaN, so the worst error is taken by hand).
  if (analytic.v.size() != x.v.size()) return INFINITY;
  for (double g : analytic.v)
    if (!std::isfinite(g)) return INFINITY;
  auto loss = [&](const ref::Array& in) {
    const ref::Array y = f(in);
    double s = 0;
    for (std::size_t i = 0; i < y.v.size(); ++i) s += y.v[i] * dy.v[i];
    return s;
  };
  std::vector<std::size_t> idx;
  if (x.numel() <= samples) {
    for (std::size_t i = 0; i < x.v.size(); ++i) idx.push_back(i);
  } else {
    std::uniform_int_distribution<std::size_t> u(0, x.v.size() - 1);
    for (int i = 0; i < samples; ++i) idx.push_back(u(rng()));
  }
  double worst = 0;
  const double h = 1e-6;
  for (std::size_t i : idx) {
    ref::Array xp = x, xm = x;
    xp.v[i] += h;
    xm.v[i] -= h;
    const double numeric = (loss(xp) - loss(xm)) / (2 * h);
    const double e = std::abs(numeric - analytic.v[i]) / std::max(1.0, std::abs(numeric));
    if (!(e <= worst)) worst = e;  // NaN (a non-finite reference) wins too
  }
  return worst;
}

}  // namespace kp::test
