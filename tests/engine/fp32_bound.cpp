#include "tests/engine/fp32_bound.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace kp::test {

double Fp32Bound::at(std::size_t i) const {
  const double n = (terms + 2 * ulps) * fp32::kRoundoff;
  return n / (1 - n) * magnitude.v[i] + terms * fp32::kMinNormal;
}

ref::Array abs(const ref::Array& a) {
  ref::Array r = a;
  for (double& v : r.v) v = std::abs(v);
  return r;
}

ref::Array float_exact(ref::Array a) {
  for (double& v : a.v) v = static_cast<float>(v);
  return a;
}

Fp32Bound exact(const ref::Array& want) { return {0, 0, abs(want)}; }
Fp32Bound rounded(const ref::Array& want, double ops) { return {ops, 0, abs(want)}; }

::testing::AssertionResult within_fp32(const std::vector<float>& got, const ref::Array& want, const Fp32Bound& bound) {
  if (got.size() != want.v.size() || bound.magnitude.v.size() != want.v.size())
    return ::testing::AssertionFailure() << "sizes differ: device " << got.size() << ", reference " << want.v.size()
                                         << ", bound " << bound.magnitude.v.size();
  std::size_t over = 0, worst = 0;
  double worst_ratio = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    const double err = std::abs(static_cast<double>(got[i]) - want.v[i]), b = bound.at(i);
    const double ratio = err == 0 ? 0 : (b > 0 ? err / b : std::numeric_limits<double>::infinity());
    if (!(err <= b)) ++over;  // NaN counts
    if (!(ratio <= worst_ratio)) {
      worst_ratio = ratio;
      worst = i;
    }
  }
  if (over == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << over << " of " << got.size() << " elements outside the fp32 bound (terms "
                                       << bound.terms << ", ulps " << bound.ulps << "); worst at flat index " << worst
                                       << ": device " << got[worst] << ", reference " << want.v[worst] << ", bound "
                                       << bound.at(worst) << " (" << worst_ratio << " x)";
}

::testing::AssertionResult within_fp32(const Tensor& got, const ref::Array& want, const Fp32Bound& bound) {
  return within_fp32(got.download(), want, bound);
}

Fp32Bound conv2d_bound(const ref::Array& x, const ref::Array& w, const ref::Array* bias, int dilation) {
  const ref::Array ab = bias ? abs(*bias) : ref::Array();
  const double taps = static_cast<double>(w.dim(1) * w.dim(2) * w.dim(3));
  return sums(taps + 1, ref::conv2d(abs(x), abs(w), bias ? &ab : nullptr, dilation));
}

Conv2dGradBounds conv2d_backward_bounds(const ref::Array& x, const ref::Array& w, const ref::Array& dy, int dilation) {
  auto m = ref::conv2d_backward(abs(x), abs(w), abs(dy), dilation);
  const double per_input = static_cast<double>(w.dim(0) * w.dim(2) * w.dim(3));
  const double per_weight = static_cast<double>(x.dim(0) * x.dim(2) * x.dim(3));
  return {sums(per_input, std::move(m.dx)), sums(per_weight, std::move(m.dw)), sums(per_weight, std::move(m.db))};
}

namespace {

std::int64_t plane(const ref::Array& a) { return a.dim(2) * a.dim(3); }

}  // namespace

// p = exp(x - max) / sum exp(x - max): the sum's hw terms, the subtraction's rounding (an
// argument error of u|x - max| is that much relative in exp), exp's 3 + 2|x - max| ULP, the
// division; every term is positive, so the magnitude is p itself.
Fp32Bound spatial_softmax_bound(const ref::Array& logits) {
  const std::int64_t hw = plane(logits), rows = logits.numel() / hw;
  double range = 0;
  for (std::int64_t r = 0; r < rows; ++r) {
    const auto first = logits.v.begin() + r * hw;
    const auto [lo, hi] = std::minmax_element(first, first + hw);
    range = std::max(range, *hi - *lo);
  }
  return {static_cast<double>(hw) + 3, fp32::exp_ulps(range) + range + fp32::kDivide,
          abs(ref::spatial_softmax(logits))};
}

// dx = p (dy - sum p dy).
Fp32Bound spatial_softmax_backward_bound(const ref::Array& p, const ref::Array& dy) {
  const std::int64_t hw = plane(p), rows = p.numel() / hw;
  ref::Array m(p.shape);
  for (std::int64_t r = 0; r < rows; ++r) {
    double s = 0;
    for (std::int64_t i = r * hw; i < (r + 1) * hw; ++i) s += std::abs(p.v[i] * dy.v[i]);
    for (std::int64_t i = r * hw; i < (r + 1) * hw; ++i) m.v[i] = std::abs(p.v[i]) * (std::abs(dy.v[i]) + s);
  }
  return {static_cast<double>(hw) + 2, 0, std::move(m)};
}

namespace {

// Row r of map (b, v) applied to point (b, k), on absolute values when `absolute`.
double map_row(const ref::Array& m, const ref::Array& x, std::int64_t b, std::int64_t v, std::int64_t k, int r,
               bool absolute) {
  const auto mb = static_cast<std::size_t>(((b * m.dim(1) + v) * 16) + r * 4);
  const auto xb = static_cast<std::size_t>((b * x.dim(1) + k) * 3);
  auto f = [&](double a) { return absolute ? std::abs(a) : a; };
  double s = f(m.v[mb + 3]);
  for (std::size_t c = 0; c < 3; ++c) s += f(m.v[mb + c]) * f(x.v[xb + c]);
  return s;
}

}  // namespace

// y_j = h_j / h_3 with h = m [x, 1] (4 terms each): |dy_j| <= (H_j + |y_j| H_3) / |h_3| times
// gamma(4), plus the division's 2.5 ULP, where H is h on absolute values.
Fp32Bound project_points_bound(const ref::Array& m, const ref::Array& x) {
  ref::Array out({m.dim(0), m.dim(1), x.dim(1), 2});
  std::size_t i = 0;
  for (std::int64_t b = 0; b < m.dim(0); ++b)
    for (std::int64_t v = 0; v < m.dim(1); ++v)
      for (std::int64_t k = 0; k < x.dim(1); ++k) {
        const double h3 = std::abs(map_row(m, x, b, v, k, 3, false)), a3 = map_row(m, x, b, v, k, 3, true);
        for (int j = 0; j < 2; ++j) {
          const double y = std::abs(map_row(m, x, b, v, k, j, false)) / h3;
          out.v[i++] = (map_row(m, x, b, v, k, j, true) + y * a3) / h3;
        }
      }
  return {5, fp32::kDivide, std::move(out)};
}

// dx_c = sum_v (g_0 (m_0c - y_0 m_3c) + g_1 (m_1c - y_1 m_3c)) / h_3: the same sum on absolute
// values, with each y widened by its own bound's magnitude and 1 / h_3's relative error H_3 / |h_3|.
Fp32Bound project_points_backward_bound(const ref::Array& m, const ref::Array& x, const ref::Array& g) {
  const Fp32Bound yb = project_points_bound(m, x);
  ref::Array out(x.shape);
  for (std::int64_t b = 0; b < m.dim(0); ++b)
    for (std::int64_t v = 0; v < m.dim(1); ++v)
      for (std::int64_t k = 0; k < x.dim(1); ++k) {
        const double h3 = std::abs(map_row(m, x, b, v, k, 3, false)), cond = 1 + map_row(m, x, b, v, k, 3, true) / h3;
        const auto gi = static_cast<std::size_t>(((b * m.dim(1) + v) * x.dim(1) + k) * 2);
        const auto mb = static_cast<std::size_t>((b * m.dim(1) + v) * 16);
        for (std::size_t c = 0; c < 3; ++c) {
          double s = 0;
          for (std::size_t j = 0; j < 2; ++j) {
            const double y = std::abs(map_row(m, x, b, v, k, static_cast<int>(j), false)) / h3 + yb.magnitude.v[gi + j];
            s += std::abs(g.v[gi + j]) * (std::abs(m.v[mb + 4 * j + c]) + y * std::abs(m.v[mb + 12 + c]));
          }
          out.v[static_cast<std::size_t>((b * x.dim(1) + k) * 3) + c] += s * cond / h3;
        }
      }
  return {2.0 * static_cast<double>(m.dim(1)) + 12, 2 * fp32::kDivide, std::move(out)};
}

namespace {

double gamma_of(const ref::Array* gamma, std::int64_t c) {
  return gamma ? std::abs(gamma->v[static_cast<std::size_t>(c)]) : 1.0;
}

// x[n, c, i] for the flat index i of a plane.
double element(const ref::Array& a, std::int64_t n, std::int64_t c, std::int64_t i) {
  return a.v[static_cast<std::size_t>((n * a.dim(1) + c) * plane(a) + i)];
}

}  // namespace

// The statistics take one pass per plane (sums of x - x0 and (x - x0)^2 about the plane's first
// element x0; the difference of the two cancels within the larger, 2 mean (x - x0)^2), then the
// planes merge (Chan et al.: their means' differences D, each mean carrying one rounding of its size
// per plane merged). Across ranks they take two passes (about the mean, whose error enters squared).
// Every stage is bounded by gamma(T) with T = 3M + 16 for M elements per channel; the per-element
// bounds follow from the statistics': y = (x - mean) invstd gamma + beta (or x a + b, the folded
// form), dx = gamma invstd (dy - mean dy - xhat mean(dy xhat)).
BatchNormBounds batch_norm_train_bounds(const ref::Array& x, const ref::Array* gamma, const ref::Array& beta,
                                        double eps, const ref::Array& dy, const ref::Array* running_mean,
                                        const ref::Array* running_var, double momentum) {
  const std::int64_t n = x.dim(0), ch = x.dim(1), hw = plane(x);
  const double count = static_cast<double>(n * hw), terms = 3 * count + 16;
  const double g_t = terms * fp32::kRoundoff / (1 - terms * fp32::kRoundoff);
  const auto f = ref::batch_norm_train(x, gamma, beta, eps);
  BatchNormBounds b{{terms + 4, fp32::kInverseSqrt + 2 * fp32::kDivide, ref::Array(x.shape)},
                    {terms, 2 * fp32::kDivide, ref::Array({ch})},
                    {terms, fp32::kInverseSqrt + 2 * fp32::kDivide, ref::Array({ch})},
                    {terms + 8, fp32::kInverseSqrt + 2 * fp32::kDivide, ref::Array(x.shape)},
                    {terms + 4, fp32::kInverseSqrt, ref::Array({ch})},
                    {count, 0, ref::Array({ch})},
                    {terms + 4, 2 * fp32::kDivide, ref::Array({ch})},
                    {terms + 6, 3 * fp32::kDivide, ref::Array({ch})}};
  for (std::int64_t c = 0; c < ch; ++c) {
    const auto k = static_cast<std::size_t>(c);
    const double mean = f.mean.v[k], var = f.var.v[k], invstd = f.invstd.v[k], ga = gamma_of(gamma, c);
    double abs_x = 0, shifted = 0, shifted_sq = 0, spread = 0;
    for (std::int64_t b0 = 0; b0 < n; ++b0) {
      const double x0 = element(x, b0, c, 0);
      double plane_sum = 0;
      for (std::int64_t i = 0; i < hw; ++i) {
        const double v = element(x, b0, c, i);
        abs_x += std::abs(v);
        shifted += std::abs(v - x0);
        shifted_sq += (v - x0) * (v - x0);
        plane_sum += v;
      }
      spread = std::max(spread, std::abs(plane_sum / static_cast<double>(hw) - mean));
    }
    abs_x /= count;
    shifted /= count;
    shifted_sq /= count;
    const double mag_mean = abs_x + shifted;
    const double mag_var =
        2 * shifted_sq + var + 2 * spread * (static_cast<double>(n) + 3) * abs_x / terms + g_t * mag_mean * mag_mean;
    const double cond = std::max(1.0, mag_var / (var + eps));  // invstd's relative error over gamma(T)
    b.mean.magnitude.v[k] = mag_mean;
    b.invstd.magnitude.v[k] = invstd * cond;
    // running = momentum running + (1 - momentum) statistic (the variance unbiased: times M / (M - 1)).
    if (running_mean && running_var) {
      b.running_mean.magnitude.v[k] = momentum * std::abs(running_mean->v[k]) + (1 - momentum) * mag_mean;
      b.running_var.magnitude.v[k] =
          momentum * std::abs(running_var->v[k]) + (1 - momentum) * mag_var * count / std::max(1.0, count - 1);
    }
    // xhat's magnitude per element, and the sums the backward takes over it.
    double abs_dy = 0, abs_dy_xhat = 0;
    std::vector<double> xhat(static_cast<std::size_t>(n * hw));
    for (std::int64_t b0 = 0; b0 < n; ++b0)
      for (std::int64_t i = 0; i < hw; ++i) {
        const double v = element(x, b0, c, i), d = std::abs(element(dy, b0, c, i));
        // From x, or recovered from an output y: (y - beta) / (gamma invstd) carries y's error.
        const double xh = invstd * (std::abs(v) + mag_mean + std::abs(v - mean) * cond) + std::abs(beta.v[k]) / ga;
        xhat[static_cast<std::size_t>(b0 * hw + i)] = xh;
        abs_dy += d;
        abs_dy_xhat += d * xh;
      }
    b.dbeta.magnitude.v[k] = abs_dy;
    b.dgamma.magnitude.v[k] = abs_dy_xhat;
    for (std::int64_t b0 = 0; b0 < n; ++b0)
      for (std::int64_t i = 0; i < hw; ++i) {
        const auto at = static_cast<std::size_t>((b0 * ch + c) * hw + i);
        const double xh = xhat[static_cast<std::size_t>(b0 * hw + i)];
        b.y.magnitude.v[at] = ga * xh;
        b.dx.magnitude.v[at] = ga * invstd * (std::abs(dy.v[at]) + (abs_dy + 2 * xh * abs_dy_xhat) / count) * cond;
      }
  }
  return b;
}

// At inference: invstd = inversesqrt(rv + eps), y = (x - rm) invstd gamma + beta, dx = dy gamma
// invstd, dgamma = sum dy xhat, dbeta = sum dy.
BatchNormBounds batch_norm_eval_bounds(const ref::Array& x, const ref::Array* gamma, const ref::Array& beta,
                                       const ref::Array& running_mean, const ref::Array& running_var, double eps,
                                       const ref::Array& dy) {
  const std::int64_t n = x.dim(0), ch = x.dim(1), hw = plane(x);
  const double count = static_cast<double>(n * hw);
  BatchNormBounds b{{8, fp32::kInverseSqrt, ref::Array(x.shape)},
                    exact(running_mean),
                    {2, fp32::kInverseSqrt, ref::Array({ch})},
                    {4, fp32::kInverseSqrt, ref::Array(x.shape)},
                    {count + 4, fp32::kInverseSqrt, ref::Array({ch})},
                    {count, 0, ref::Array({ch})},
                    exact(running_mean),
                    exact(running_var)};
  for (std::int64_t c = 0; c < ch; ++c) {
    const auto k = static_cast<std::size_t>(c);
    const double rm = std::abs(running_mean.v[k]), ga = gamma_of(gamma, c);
    const double invstd = 1 / std::sqrt(running_var.v[k] + eps);
    b.invstd.magnitude.v[k] = invstd;
    for (std::int64_t b0 = 0; b0 < n; ++b0)
      for (std::int64_t i = 0; i < hw; ++i) {
        const auto at = static_cast<std::size_t>((b0 * ch + c) * hw + i);
        const double xh = invstd * (std::abs(x.v[at]) + rm) + std::abs(beta.v[k]) / ga;
        const double d = std::abs(dy.v[at]);
        b.y.magnitude.v[at] = ga * xh;
        b.dx.magnitude.v[at] = ga * invstd * d;
        b.dgamma.magnitude.v[k] += d * xh;
        b.dbeta.magnitude.v[k] += d;
      }
  }
  return b;
}

}  // namespace kp::test
