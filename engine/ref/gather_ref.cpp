#include "engine/ref/reference.h"

namespace kp::ref {

namespace {
bool inside(int i, std::int64_t l) { return i >= 0 && i < l; }
}  // namespace

Array gather_pixels(const Array& x, const std::vector<int>& idx, std::int64_t points) {
  const std::int64_t n = x.dim(0), c = x.dim(1), l = x.dim(2) * x.dim(3);
  Array y({n, c, 1, points});
  for (std::int64_t s = 0; s < n; ++s)
    for (std::int64_t ch = 0; ch < c; ++ch)
      for (std::int64_t p = 0; p < points; ++p) {
        const int at = idx[static_cast<std::size_t>(s * points + p)];
        y.v[static_cast<std::size_t>((s * c + ch) * points + p)] =
            inside(at, l) ? x.v[static_cast<std::size_t>((s * c + ch) * l + at)] : 0.0;
      }
  return y;
}

Array gather_pixels_backward(const std::vector<int>& idx, const Array& dy, const Shape& x_shape) {
  const std::int64_t n = x_shape[0], c = x_shape[1], l = x_shape[2] * x_shape[3], points = dy.dim(3);
  Array dx(x_shape);
  for (std::int64_t s = 0; s < n; ++s)
    for (std::int64_t ch = 0; ch < c; ++ch)
      for (std::int64_t p = 0; p < points; ++p) {
        const int at = idx[static_cast<std::size_t>(s * points + p)];
        if (inside(at, l))
          dx.v[static_cast<std::size_t>((s * c + ch) * l + at)] +=
              dy.v[static_cast<std::size_t>((s * c + ch) * points + p)];
      }
  return dx;
}

}  // namespace kp::ref
