#include <cmath>

#include "engine/ref/reference.h"

namespace kp::ref {

namespace {
double guard(double w) { return std::abs(w) < 1e-6 ? (w < 0 ? -1e-6 : 1e-6) : w; }
// Row r of map (b, v) applied to point (b, k).
double row(const Array& m, const Array& x, std::int64_t b, std::int64_t v, std::int64_t k, int r) {
  const std::int64_t mb = (b * m.dim(1) + v) * 16 + r * 4, xb = (b * x.dim(1) + k) * 3;
  double s = m.v[static_cast<std::size_t>(mb + 3)];
  for (int c = 0; c < 3; ++c) s += m.v[static_cast<std::size_t>(mb + c)] * x.v[static_cast<std::size_t>(xb + c)];
  return s;
}
}  // namespace

Array project_points(const Array& m, const Array& x) {
  Array out({m.dim(0), m.dim(1), x.dim(1), 2});
  std::size_t i = 0;
  for (std::int64_t b = 0; b < m.dim(0); ++b)
    for (std::int64_t v = 0; v < m.dim(1); ++v)
      for (std::int64_t k = 0; k < x.dim(1); ++k) {
        const double w = guard(row(m, x, b, v, k, 3));
        out.v[i++] = row(m, x, b, v, k, 0) / w;
        out.v[i++] = row(m, x, b, v, k, 1) / w;
      }
  return out;
}

Array project_points_backward(const Array& m, const Array& x, const Array& g) {
  Array dx(x.shape);
  for (std::int64_t b = 0; b < m.dim(0); ++b)
    for (std::int64_t v = 0; v < m.dim(1); ++v)
      for (std::int64_t k = 0; k < x.dim(1); ++k) {
        const double w = guard(row(m, x, b, v, k, 3));
        const double u = row(m, x, b, v, k, 0) / w, vv = row(m, x, b, v, k, 1) / w;
        const std::size_t gi = static_cast<std::size_t>(((b * m.dim(1) + v) * x.dim(1) + k) * 2);
        const std::int64_t mb = (b * m.dim(1) + v) * 16;
        for (int c = 0; c < 3; ++c) {
          const double m0 = m.v[static_cast<std::size_t>(mb + c)], m1 = m.v[static_cast<std::size_t>(mb + 4 + c)],
                       m3 = m.v[static_cast<std::size_t>(mb + 12 + c)];
          dx.v[static_cast<std::size_t>((b * x.dim(1) + k) * 3 + c)] +=
              (g.v[gi] * (m0 - u * m3) + g.v[gi + 1] * (m1 - vv * m3)) / w;
        }
      }
  return dx;
}

Array row_min(const Array& x) {
  Array out({x.dim(0)});
  for (std::int64_t r = 0; r < x.dim(0); ++r) {
    double best = x.v[static_cast<std::size_t>(r * x.dim(1))];
    for (std::int64_t j = 1; j < x.dim(1); ++j) best = std::min(best, x.v[static_cast<std::size_t>(r * x.dim(1) + j)]);
    out.v[static_cast<std::size_t>(r)] = best;
  }
  return out;
}

Array row_min_backward(const Array& x, const Array& g) {
  Array dx(x.shape);
  for (std::int64_t r = 0; r < x.dim(0); ++r) {
    std::int64_t at = 0;
    for (std::int64_t j = 1; j < x.dim(1); ++j)
      if (x.v[static_cast<std::size_t>(r * x.dim(1) + j)] < x.v[static_cast<std::size_t>(r * x.dim(1) + at)]) at = j;
    dx.v[static_cast<std::size_t>(r * x.dim(1) + at)] = g.v[static_cast<std::size_t>(r)];
  }
  return dx;
}

Array channel_affine(const Array& x, const Array& scale, const Array& shift) {
  Array y(x.shape);
  for (std::int64_t n = 0; n < x.dim(0); ++n)
    for (std::int64_t c = 0; c < x.dim(1); ++c)
      for (std::int64_t i = 0; i < x.dim(2); ++i)
        for (std::int64_t j = 0; j < x.dim(3); ++j)
          y.at(n, c, i, j) =
              x.at(n, c, i, j) * scale.v[static_cast<std::size_t>(c)] + shift.v[static_cast<std::size_t>(c)];
  return y;
}

}  // namespace kp::ref
