#include "engine/ref/reference.h"

namespace kp::ref {

namespace {
// Calls f(b, co, i, j, ci, ky, kx, yy, xx) for every product of a 'same'-padded convolution:
// output pixel (i, j) of channel co meets input pixel (yy, xx) of channel ci through tap (ky, kx).
template <class F>
void for_each_product(const Array& x, const Array& w, int d, F f) {
  const std::int64_t n = x.dim(0), cin = x.dim(1), h = x.dim(2), wd = x.dim(3);
  const std::int64_t cout = w.dim(0), k = w.dim(2), r = k / 2;
  for (std::int64_t b = 0; b < n; ++b)
    for (std::int64_t co = 0; co < cout; ++co)
      for (std::int64_t i = 0; i < h; ++i)
        for (std::int64_t j = 0; j < wd; ++j)
          for (std::int64_t ci = 0; ci < cin; ++ci)
            for (std::int64_t ky = 0; ky < k; ++ky) {
              const std::int64_t yy = i + (ky - r) * d;
              if (yy < 0 || yy >= h) continue;
              for (std::int64_t kx = 0; kx < k; ++kx) {
                const std::int64_t xx = j + (kx - r) * d;
                if (xx >= 0 && xx < wd) f(b, co, i, j, ci, ky, kx, yy, xx);
              }
            }
}
}  // namespace

Array conv2d(const Array& x, const Array& w, const Array* bias, int d) {
  Array y({x.dim(0), w.dim(0), x.dim(2), x.dim(3)});
  for (std::int64_t b = 0; b < y.dim(0); ++b)
    for (std::int64_t co = 0; co < y.dim(1); ++co)
      for (std::int64_t i = 0; i < y.dim(2); ++i)
        for (std::int64_t j = 0; j < y.dim(3); ++j)
          y.at(b, co, i, j) = bias ? bias->v[static_cast<std::size_t>(co)] : 0.0;
  for_each_product(x, w, d, [&](auto b, auto co, auto i, auto j, auto ci, auto ky, auto kx, auto yy, auto xx) {
    y.at(b, co, i, j) += w.at(co, ci, ky, kx) * x.at(b, ci, yy, xx);
  });
  return y;
}

Conv2dGrads conv2d_backward(const Array& x, const Array& w, const Array& dy, int d) {
  Conv2dGrads g{Array(x.shape), Array(w.shape), Array({w.dim(0)})};
  for (std::int64_t b = 0; b < dy.dim(0); ++b)
    for (std::int64_t co = 0; co < dy.dim(1); ++co)
      for (std::int64_t i = 0; i < dy.dim(2); ++i)
        for (std::int64_t j = 0; j < dy.dim(3); ++j) g.db.v[static_cast<std::size_t>(co)] += dy.at(b, co, i, j);
  for_each_product(x, w, d, [&](auto b, auto co, auto i, auto j, auto ci, auto ky, auto kx, auto yy, auto xx) {
    const double gy = dy.at(b, co, i, j);
    g.dw.at(co, ci, ky, kx) += gy * x.at(b, ci, yy, xx);
    g.dx.at(b, ci, yy, xx) += gy * w.at(co, ci, ky, kx);
  });
  return g;
}

}  // namespace kp::ref
