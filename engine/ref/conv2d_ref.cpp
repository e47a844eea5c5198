#include "engine/ref/reference.h"

namespace kp::ref {

Array conv2d(const Array& x, const Array& w, const Array* bias, int d) {
  const std::int64_t n = x.dim(0), cin = x.dim(1), h = x.dim(2), wd = x.dim(3);
  const std::int64_t cout = w.dim(0), k = w.dim(2), r = k / 2;
  Array y({n, cout, h, wd});
  for (std::int64_t b = 0; b < n; ++b)
    for (std::int64_t co = 0; co < cout; ++co)
      for (std::int64_t i = 0; i < h; ++i)
        for (std::int64_t j = 0; j < wd; ++j) {
          double acc = bias ? bias->v[static_cast<std::size_t>(co)] : 0.0;
          for (std::int64_t ci = 0; ci < cin; ++ci)
            for (std::int64_t ky = 0; ky < k; ++ky) {
              const std::int64_t yy = i + (ky - r) * d;
              if (yy < 0 || yy >= h) continue;
              for (std::int64_t kx = 0; kx < k; ++kx) {
                const std::int64_t xx = j + (kx - r) * d;
                if (xx < 0 || xx >= wd) continue;
                acc += w.at(co, ci, ky, kx) * x.at(b, ci, yy, xx);
              }
            }
          y.at(b, co, i, j) = acc;
        }
  return y;
}

Conv2dGrads conv2d_backward(const Array& x, const Array& w, const Array& dy, int d) {
  const std::int64_t n = x.dim(0), cin = x.dim(1), h = x.dim(2), wd = x.dim(3);
  const std::int64_t cout = w.dim(0), k = w.dim(2), r = k / 2;
  Conv2dGrads g{Array(x.shape), Array(w.shape), Array({cout})};
  for (std::int64_t b = 0; b < n; ++b)
    for (std::int64_t co = 0; co < cout; ++co)
      for (std::int64_t i = 0; i < h; ++i)
        for (std::int64_t j = 0; j < wd; ++j) {
          const double gy = dy.at(b, co, i, j);
          g.db.v[static_cast<std::size_t>(co)] += gy;
          for (std::int64_t ci = 0; ci < cin; ++ci)
            for (std::int64_t ky = 0; ky < k; ++ky) {
              const std::int64_t yy = i + (ky - r) * d;
              if (yy < 0 || yy >= h) continue;
              for (std::int64_t kx = 0; kx < k; ++kx) {
                const std::int64_t xx = j + (kx - r) * d;
                if (xx < 0 || xx >= wd) continue;
                g.dw.at(co, ci, ky, kx) += gy * x.at(b, ci, yy, xx);
                g.dx.at(b, ci, yy, xx) += gy * w.at(co, ci, ky, kx);
              }
            }
        }
  return g;
}

}  // namespace kp::ref
