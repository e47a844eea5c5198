#include <cmath>

#include "engine/ref/reference.h"

namespace kp::ref {

namespace {
// Runs f(row base, row length) over the (n, c) maps of an NCHW array.
template <class F>
void for_rows(const Shape& s, F f) {
  const std::int64_t len = s[2] * s[3];
  for (std::int64_t r = 0; r < s[0] * s[1]; ++r)
    f(static_cast<std::size_t>(r), static_cast<std::size_t>(r * len), static_cast<std::size_t>(len));
}
}  // namespace

Array spatial_softmax(const Array& x) {
  Array y(x.shape);
  for_rows(x.shape, [&](std::size_t, std::size_t base, std::size_t len) {
    double mx = -INFINITY;
    for (std::size_t i = 0; i < len; ++i) mx = std::max(mx, x.v[base + i]);
    double s = 0;
    for (std::size_t i = 0; i < len; ++i) s += std::exp(x.v[base + i] - mx);
    for (std::size_t i = 0; i < len; ++i) y.v[base + i] = std::exp(x.v[base + i] - mx) / s;
  });
  return y;
}

Array spatial_softmax_backward(const Array& y, const Array& dy) {
  Array dx(y.shape);
  for_rows(y.shape, [&](std::size_t, std::size_t base, std::size_t len) {
    double s = 0;
    for (std::size_t i = 0; i < len; ++i) s += dy.v[base + i] * y.v[base + i];
    for (std::size_t i = 0; i < len; ++i) dx.v[base + i] = y.v[base + i] * (dy.v[base + i] - s);
  });
  return dx;
}

Array expect_grid(const Array& prob) {
  Array uv({prob.dim(0), prob.dim(1), 2});
  const auto w = static_cast<std::size_t>(prob.dim(3));
  for_rows(prob.shape, [&](std::size_t r, std::size_t base, std::size_t len) {
    double su = 0, sv = 0;
    for (std::size_t i = 0; i < len; ++i) {
      su += prob.v[base + i] * static_cast<double>(i % w);
      sv += prob.v[base + i] * static_cast<double>(i / w);
    }
    uv.v[2 * r] = su;
    uv.v[2 * r + 1] = sv;
  });
  return uv;
}

Array expect_grid_backward(const Array& duv, const Shape& prob_shape) {
  Array dp(prob_shape);
  const auto w = static_cast<std::size_t>(prob_shape[3]);
  for_rows(prob_shape, [&](std::size_t r, std::size_t base, std::size_t len) {
    for (std::size_t i = 0; i < len; ++i)
      dp.v[base + i] = duv.v[2 * r] * static_cast<double>(i % w) + duv.v[2 * r + 1] * static_cast<double>(i / w);
  });
  return dp;
}

Array expect_map(const Array& prob, const Array& m) {
  Array e({prob.dim(0), prob.dim(1)});
  for_rows(prob.shape, [&](std::size_t r, std::size_t base, std::size_t len) {
    for (std::size_t i = 0; i < len; ++i) e.v[r] += prob.v[base + i] * m.v[base + i];
  });
  return e;
}

std::pair<Array, Array> expect_map_backward(const Array& prob, const Array& m, const Array& de) {
  Array dp(prob.shape), dm(prob.shape);
  for_rows(prob.shape, [&](std::size_t r, std::size_t base, std::size_t len) {
    for (std::size_t i = 0; i < len; ++i) {
      dp.v[base + i] = de.v[r] * m.v[base + i];
      dm.v[base + i] = de.v[r] * prob.v[base + i];
    }
  });
  return {dp, dm};
}

Array spatial_mean(const Array& x) {
  Array y({x.dim(0), x.dim(1)});
  for_rows(x.shape, [&](std::size_t r, std::size_t base, std::size_t len) {
    for (std::size_t i = 0; i < len; ++i) y.v[r] += x.v[base + i];
    y.v[r] /= static_cast<double>(len);
  });
  return y;
}

Array spatial_mean_backward(const Array& dy, const Shape& x_shape) {
  Array dx(x_shape);
  for_rows(x_shape, [&](std::size_t r, std::size_t base, std::size_t len) {
    for (std::size_t i = 0; i < len; ++i) dx.v[base + i] = dy.v[r] / static_cast<double>(len);
  });
  return dx;
}

}  // namespace kp::ref
