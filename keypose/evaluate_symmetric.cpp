#include "keypose/evaluate_symmetric.h"

#include <cmath>
#include <map>
#include <numbers>

#include "core/error.h"

namespace kp {

namespace {

using SampleKeypoints = std::map<int, const KeypointResult*>;  // labelled keypoint -> its result

// Every sample's keypoints, each sample checked to have all of sym.
std::map<int, SampleKeypoints> by_sample(const EvalReport& r, const std::vector<int>& sym, const char* what) {
  std::map<int, SampleKeypoints> s;
  for (const auto& k : r.keypoints) s[k.sample][k.keypoint] = &k;
  for (const auto& [sample, ks] : s)
    for (int k : sym) KP_REQUIRE(ks.count(k), what, ": sample ", sample, " has no keypoint ", k);
  return s;
}

// The direction from image point a to b, folded to [0, 180) degrees (a pair has no order).
double direction_deg(const Eigen::Vector3d& a_uvd, const Eigen::Vector3d& b_uvd) {
  const Eigen::Vector2d d = (b_uvd - a_uvd).head<2>();
  return std::fmod(std::atan2(d.y(), d.x()) * 180.0 / std::numbers::pi + 360.0, 180.0);
}

}  // namespace

double symmetric_spread(const EvalReport& r, const std::vector<int>& sym) {
  KP_REQUIRE(sym.size() >= 2, "symmetric_spread: sym names ", sym.size(), " keypoints; a spread needs two or more");
  double predicted = 0, labelled = 0;
  for (const auto& [sample, ks] : by_sample(r, sym, "symmetric_spread"))
    for (std::size_t a = 0; a < sym.size(); ++a)
      for (std::size_t b = a + 1; b < sym.size(); ++b) {
        const KeypointResult &i = *ks.at(sym[a]), &j = *ks.at(sym[b]);
        predicted += (i.predicted_xyz - j.predicted_xyz).norm();
        labelled += (i.true_xyz - j.true_xyz).norm();
      }
  KP_REQUIRE(labelled > 0, "symmetric_spread: the labelled symmetric keypoints coincide in every sample");
  return predicted / labelled;
}

std::vector<SymmetricBin> symmetric_by_direction(const EvalReport& r, const std::vector<int>& sym, int bins) {
  KP_REQUIRE(sym.size() == 2, "symmetric_by_direction: sym names ", sym.size(), " keypoints; a pair is two");
  KP_REQUIRE(bins >= 1, "symmetric_by_direction: ", bins, " bins; give one or more");
  std::vector<SymmetricBin> out(static_cast<std::size_t>(bins));
  std::vector<double> predicted(out.size()), labelled(out.size()), error(out.size()), turned(out.size());
  const double width = 180.0 / bins;
  for (std::size_t b = 0; b < out.size(); ++b) {
    out[b].from_deg = width * static_cast<double>(b);
    out[b].to_deg = width * static_cast<double>(b + 1);
  }
  for (const auto& [sample, ks] : by_sample(r, sym, "symmetric_by_direction")) {
    const KeypointResult &i = *ks.at(sym[0]), &j = *ks.at(sym[1]);
    const double deg = direction_deg(i.true_uvd, j.true_uvd);
    const auto b = std::min(out.size() - 1, static_cast<std::size_t>(deg / width));
    ++out[b].samples;
    predicted[b] += (i.predicted_xyz - j.predicted_xyz).norm();
    labelled[b] += (i.true_xyz - j.true_xyz).norm();
    error[b] += i.error_mm + j.error_mm;
    const double apart = std::abs(direction_deg(i.predicted_uvd, j.predicted_uvd) - deg);
    turned[b] += std::min(apart, 180.0 - apart);
  }
  for (std::size_t b = 0; b < out.size(); ++b) {
    if (out[b].samples == 0) continue;
    out[b].spread = labelled[b] > 0 ? predicted[b] / labelled[b] : 0;
    out[b].pair_mae_mm = error[b] / (2.0 * out[b].samples);
    out[b].direction_error_deg = turned[b] / out[b].samples;
  }
  return out;
}

}  // namespace kp
