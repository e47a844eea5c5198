#include "engine/ref/reference.h"

#include "core/error.h"

namespace kp::ref {

Array::Array(const Shape& s, double fill) : shape(s), v(static_cast<std::size_t>(s.numel()), fill) {}

Array Array::from(const Shape& s, std::span<const float> values) {
  KP_REQUIRE(static_cast<std::int64_t>(values.size()) == s.numel(), "ref::Array: ", values.size(), " values for shape ",
             s.str());
  Array a(s);
  for (std::size_t i = 0; i < values.size(); ++i) a.v[i] = values[i];
  return a;
}

std::vector<float> Array::to_float() const { return {v.begin(), v.end()}; }

double& Array::at(std::int64_t n, std::int64_t c, std::int64_t y, std::int64_t x) {
  return v[static_cast<std::size_t>(((n * shape[1] + c) * shape[2] + y) * shape[3] + x)];
}
double Array::at(std::int64_t n, std::int64_t c, std::int64_t y, std::int64_t x) const {
  return v[static_cast<std::size_t>(((n * shape[1] + c) * shape[2] + y) * shape[3] + x)];
}

Array leaky_relu(const Array& x, double slope) {
  Array y(x.shape);
  for (std::size_t i = 0; i < x.v.size(); ++i) y.v[i] = x.v[i] > 0 ? x.v[i] : slope * x.v[i];
  return y;
}

Array leaky_relu_backward(const Array& x, const Array& dy, double slope) {
  Array dx(x.shape);
  for (std::size_t i = 0; i < x.v.size(); ++i) dx.v[i] = x.v[i] > 0 ? dy.v[i] : slope * dy.v[i];
  return dx;
}

Array concat_channels(const std::vector<Array>& parts) {
  std::int64_t c = 0;
  for (auto& p : parts) c += p.dim(1);
  const auto& s = parts[0].shape;
  Array out({s[0], c, s[2], s[3]});
  std::int64_t c0 = 0;
  for (auto& p : parts) {
    for (std::int64_t n = 0; n < s[0]; ++n)
      for (std::int64_t k = 0; k < p.dim(1); ++k)
        for (std::int64_t y = 0; y < s[2]; ++y)
          for (std::int64_t x = 0; x < s[3]; ++x) out.at(n, c0 + k, y, x) = p.at(n, k, y, x);
    c0 += p.dim(1);
  }
  return out;
}

std::vector<Array> concat_channels_backward(const Array& dy, const std::vector<std::int64_t>& channels) {
  std::vector<Array> out;
  std::int64_t c0 = 0;
  for (auto c : channels) {
    Array d({dy.dim(0), c, dy.dim(2), dy.dim(3)});
    for (std::int64_t n = 0; n < dy.dim(0); ++n)
      for (std::int64_t k = 0; k < c; ++k)
        for (std::int64_t y = 0; y < dy.dim(2); ++y)
          for (std::int64_t x = 0; x < dy.dim(3); ++x) d.at(n, k, y, x) = dy.at(n, c0 + k, y, x);
    out.push_back(std::move(d));
    c0 += c;
  }
  return out;
}

Array crop_spatial(const Array& x, std::int64_t top, std::int64_t left, std::int64_t h, std::int64_t w) {
  Array out({x.dim(0), x.dim(1), h, w});
  for (std::int64_t n = 0; n < x.dim(0); ++n)
    for (std::int64_t c = 0; c < x.dim(1); ++c)
      for (std::int64_t y = 0; y < h; ++y)
        for (std::int64_t i = 0; i < w; ++i) out.at(n, c, y, i) = x.at(n, c, top + y, left + i);
  return out;
}

Array crop_spatial_backward(const Array& dy, const Shape& x_shape, std::int64_t top, std::int64_t left) {
  Array dx(x_shape);
  for (std::int64_t n = 0; n < dy.dim(0); ++n)
    for (std::int64_t c = 0; c < dy.dim(1); ++c)
      for (std::int64_t y = 0; y < dy.dim(2); ++y)
        for (std::int64_t i = 0; i < dy.dim(3); ++i) dx.at(n, c, top + y, left + i) = dy.at(n, c, y, i);
  return dx;
}

Array axpby(const Array& a, double alpha, const Array& b, double beta) {
  Array o(a.shape);
  for (std::size_t i = 0; i < a.v.size(); ++i) o.v[i] = alpha * a.v[i] + (beta != 0 ? beta * b.v[i] : 0.0);
  return o;
}

Array mul(const Array& a, const Array& b) {
  Array o(a.shape);
  for (std::size_t i = 0; i < a.v.size(); ++i) o.v[i] = a.v[i] * b.v[i];
  return o;
}

double sum(const Array& x) {
  double s = 0;
  for (double v : x.v) s += v;
  return s;
}

double sum_squares(const Array& x) {
  double s = 0;
  for (double v : x.v) s += v * v;
  return s;
}

}  // namespace kp::ref
