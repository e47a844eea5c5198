#include "engine/ref/reference.h"

#include <cmath>

namespace kp::ref {

namespace {
double g_of(const Array* gamma, std::int64_t c) { return gamma ? gamma->v[static_cast<std::size_t>(c)] : 1.0; }
}  // namespace

BatchNormForward batch_norm_train(const Array& x, const Array* gamma, const Array& beta, double eps) {
  const std::int64_t n = x.dim(0), ch = x.dim(1), h = x.dim(2), w = x.dim(3);
  const double m = static_cast<double>(n * h * w);
  BatchNormForward f{Array(x.shape), Array({ch}), Array({ch}), Array({ch})};
  for (std::int64_t c = 0; c < ch; ++c) {
    double s = 0;
    for (std::int64_t b = 0; b < n; ++b)
      for (std::int64_t i = 0; i < h; ++i)
        for (std::int64_t j = 0; j < w; ++j) s += x.at(b, c, i, j);
    const double mean = s / m;
    double q = 0;
    for (std::int64_t b = 0; b < n; ++b)
      for (std::int64_t i = 0; i < h; ++i)
        for (std::int64_t j = 0; j < w; ++j) q += (x.at(b, c, i, j) - mean) * (x.at(b, c, i, j) - mean);
    const auto k = static_cast<std::size_t>(c);
    f.mean.v[k] = mean;
    f.var.v[k] = q / m;
    f.invstd.v[k] = 1.0 / std::sqrt(q / m + eps);
    for (std::int64_t b = 0; b < n; ++b)
      for (std::int64_t i = 0; i < h; ++i)
        for (std::int64_t j = 0; j < w; ++j)
          f.y.at(b, c, i, j) = (x.at(b, c, i, j) - mean) * f.invstd.v[k] * g_of(gamma, c) + beta.v[k];
  }
  return f;
}

Array batch_norm_eval(const Array& x, const Array* gamma, const Array& beta, const Array& rm, const Array& rv,
                      double eps) {
  Array y(x.shape);
  for (std::int64_t b = 0; b < x.dim(0); ++b)
    for (std::int64_t c = 0; c < x.dim(1); ++c) {
      const auto k = static_cast<std::size_t>(c);
      const double is = 1.0 / std::sqrt(rv.v[k] + eps);
      for (std::int64_t i = 0; i < x.dim(2); ++i)
        for (std::int64_t j = 0; j < x.dim(3); ++j)
          y.at(b, c, i, j) = (x.at(b, c, i, j) - rm.v[k]) * is * g_of(gamma, c) + beta.v[k];
    }
  return y;
}

void batch_norm_update_running(Array& rm, Array& rv, const BatchNormForward& f, double momentum, std::int64_t count) {
  const double bessel = count > 1 ? static_cast<double>(count) / static_cast<double>(count - 1) : 1.0;
  for (std::size_t c = 0; c < rm.v.size(); ++c) {
    rm.v[c] = momentum * rm.v[c] + (1 - momentum) * f.mean.v[c];
    rv.v[c] = momentum * rv.v[c] + (1 - momentum) * f.var.v[c] * bessel;
  }
}

BatchNormGrads batch_norm_backward_train(const Array& x, const Array* gamma, const BatchNormForward& f,
                                         const Array& dy) {
  const std::int64_t n = x.dim(0), ch = x.dim(1), h = x.dim(2), w = x.dim(3);
  const double m = static_cast<double>(n * h * w);
  BatchNormGrads g{Array(x.shape), Array({ch}), Array({ch})};
  for (std::int64_t c = 0; c < ch; ++c) {
    const auto k = static_cast<std::size_t>(c);
    const double mean = f.mean.v[k], is = f.invstd.v[k];
    double sdy = 0, sdyx = 0;
    for (std::int64_t b = 0; b < n; ++b)
      for (std::int64_t i = 0; i < h; ++i)
        for (std::int64_t j = 0; j < w; ++j) {
          sdy += dy.at(b, c, i, j);
          sdyx += dy.at(b, c, i, j) * (x.at(b, c, i, j) - mean) * is;
        }
    g.dbeta.v[k] = sdy;
    g.dgamma.v[k] = sdyx;
    for (std::int64_t b = 0; b < n; ++b)
      for (std::int64_t i = 0; i < h; ++i)
        for (std::int64_t j = 0; j < w; ++j) {
          const double xhat = (x.at(b, c, i, j) - mean) * is;
          g.dx.at(b, c, i, j) = g_of(gamma, c) * is * (dy.at(b, c, i, j) - sdy / m - xhat * sdyx / m);
        }
  }
  return g;
}

BatchNormGrads batch_norm_backward_eval(const Array& x, const Array* gamma, const Array& rm, const Array& rv,
                                        double eps, const Array& dy) {
  const std::int64_t ch = x.dim(1);
  BatchNormGrads g{Array(x.shape), Array({ch}), Array({ch})};
  for (std::int64_t b = 0; b < x.dim(0); ++b)
    for (std::int64_t c = 0; c < ch; ++c) {
      const auto k = static_cast<std::size_t>(c);
      const double is = 1.0 / std::sqrt(rv.v[k] + eps);
      for (std::int64_t i = 0; i < x.dim(2); ++i)
        for (std::int64_t j = 0; j < x.dim(3); ++j) {
          const double d = dy.at(b, c, i, j);
          g.dx.at(b, c, i, j) = d * g_of(gamma, c) * is;
          g.dbeta.v[k] += d;
          g.dgamma.v[k] += d * (x.at(b, c, i, j) - rm.v[k]) * is;
        }
    }
  return g;
}

}  // namespace kp::ref
