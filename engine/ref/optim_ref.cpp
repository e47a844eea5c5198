#include <cmath>

#include "engine/ref/reference.h"

namespace kp::ref {

namespace {
// Weight decay gradient, then the per-tensor norm clip.
void prepare(const Array& w, Array& g, double clip, double wd) {
  for (std::size_t i = 0; i < g.v.size(); ++i) g.v[i] += 2.0 * wd * w.v[i];
  if (clip > 0) {
    const double norm = std::sqrt(sum_squares(g));
    if (norm > clip)
      for (double& v : g.v) v *= clip / norm;
  }
}
}  // namespace

void adam_step(Array& w, Array g, Array& m, Array& v, std::int64_t t, double lr, double b1, double b2, double eps,
               double clip, double wd) {
  prepare(w, g, clip, wd);
  const double lr_t =
      lr * std::sqrt(1 - std::pow(b2, static_cast<double>(t))) / (1 - std::pow(b1, static_cast<double>(t)));
  for (std::size_t i = 0; i < w.v.size(); ++i) {
    m.v[i] = b1 * m.v[i] + (1 - b1) * g.v[i];
    v.v[i] = b2 * v.v[i] + (1 - b2) * g.v[i] * g.v[i];
    w.v[i] -= lr_t * m.v[i] / (std::sqrt(v.v[i]) + eps);
  }
}

void sgd_step(Array& w, Array g, Array& buf, double lr, double momentum, double clip, double wd) {
  prepare(w, g, clip, wd);
  for (std::size_t i = 0; i < w.v.size(); ++i) {
    double d = g.v[i];
    if (momentum != 0) {
      d = momentum * buf.v[i] + d;
      buf.v[i] = d;
    }
    w.v[i] -= lr * d;
  }
}

}  // namespace kp::ref
