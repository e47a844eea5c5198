// The scorer (keypose/evaluate.cpp) against worked values: hand-made batches on a hand-written
// camera whose errors are known in closed form (a depth shift, a pixel offset, a mix of errors
// for <2 cm and the AUC, swapped symmetric keypoints), and the predict-the-mean baseline against
// the deviations of the real sample's targets from their mean, computed here from the loader's
// labels. Every millimetre figure of the README and BENCHMARKS.md rests on these.
// Mutations that fail here: the 3D error scaled by 1.1 (four tests fail; run by hand); the
// disparity error taken in normalised units (DepthShift...); the AUC's range 0-20 cm
// (Under2cmAndAuc...); the best permutation picked by max instead of min (SymmetricPermutation...);
// the spread's distances taken between the labelled points on both sides (SymmetricSpread...);
// the baseline's mean taken over the evaluated set instead of the training set (Baseline...).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/error.h"
#include "keypose/data/loader.h"
#include "keypose/evaluate.h"
#include "keypose/evaluate_symmetric.h"

namespace kp {
namespace {

// The camera and crop of every hand-made sample: model camera fx 400, principal point (378, 212),
// baseline 12 cm; the left crop's origin (300, 150), the right crop 30 px further left.
constexpr double kFx = 400, kCx = 378, kCy = 212, kBaseline = 0.12, kLeftX = 300, kTop = 150;
constexpr int kW = 180, kH = 120;

ModelSpec spec() {
  ModelSpec s;
  s.crop_width = kW;
  s.crop_height = kH;
  return s;
}

// Crop pixel (u, v) and disparity of a camera-frame point, from the pinhole equations.
Eigen::Vector3d crop_uvd(const Eigen::Vector3d& xyz) {
  return {kFx * xyz.x() / xyz.z() + kCx - kLeftX, kFx * xyz.y() / xyz.z() + kCy - kTop, kFx * kBaseline / xyz.z()};
}

// A batch of samples with these labelled points (camera frame, metres); `pred` gets the network's
// normalised output for the predicted points (u 2/180 - 1, v 2/120 - 1, d / 180).
struct Hand {
  tod::HostBatch batch;
  std::vector<float> pred;
  void add(const std::string& source, const std::vector<Eigen::Vector3d>& truth,
           const std::vector<Eigen::Vector3d>& predicted) {
    batch.num_kp = static_cast<int>(truth.size());
    ++batch.size;
    batch.sources.push_back(source);
    for (std::size_t j = 0; j < truth.size(); ++j) {
      const Eigen::Vector3d t = crop_uvd(truth[j]), p = crop_uvd(predicted[j]);
      for (int c = 0; c < 3; ++c) batch.uvd.push_back(static_cast<float>(t[c]));
      pred.push_back(static_cast<float>(2 * p.x() / kW - 1));
      pred.push_back(static_cast<float>(2 * p.y() / kH - 1));
      pred.push_back(static_cast<float>(p.z() / kW));
      batch.visible.push_back(1);
    }
    // Q (disparity to depth) after the crop's shift, written out: (u, v, d) -> (u + 300 - cx,
    // v + 150 - cy, fx, d / b).
    const double m[16] = {1, 0, 0, kLeftX - kCx, 0, 1, 0, kTop - kCy, 0, 0, 0, kFx, 0, 0, 1 / kBaseline, 0};
    for (double e : m) batch.crop_to_camera.push_back(static_cast<float>(e));
    for (double e : {kLeftX, kLeftX - 30, kTop}) batch.crop_origin.push_back(static_cast<float>(e));
  }
  EvalReport score(const std::vector<std::vector<int>>& perms = {{0, 1}}) const {
    EvalReport r;
    score_batch(batch, pred, spec(), perms, r.keypoints);
    finish_report(r);
    return r;
  }
};

const Eigen::Vector3d kOnAxis(0, 0, 0.6), kOffAxis(0.06, -0.045, 0.6);  // the second at (cx + 40, cy - 30) px

TEST(Scorer, PerfectPredictionsScoreZeroEverywhere) {
  Hand h;
  h.add("bottle_0/a/000001", {kOnAxis, kOffAxis}, {kOnAxis, kOffAxis});
  h.add("bottle_0/a/000002", {kOffAxis, kOnAxis}, {kOffAxis, kOnAxis});
  const MetricSummary m = h.score().overall;
  EXPECT_EQ(m.samples, 2);
  EXPECT_EQ(m.keypoints, 4);
  EXPECT_NEAR(m.mae_mm, 0, 1e-3);
  EXPECT_NEAR(m.uv_px, 0, 1e-3);
  EXPECT_NEAR(m.disparity_px, 0, 1e-4);
  EXPECT_DOUBLE_EQ(m.under_2cm, 1.0);
  EXPECT_NEAR(m.auc_10cm, 1.0, 1e-3);
}

// 10 mm further away at the same pixel: 10 mm on the optical axis, 10 mm x the ray's length per
// unit depth off it; disparity 48 / 0.6 - 48 / 0.61 px; no image error.
TEST(Scorer, DepthShiftGivesItsMillimetresAndDisparity) {
  Hand h;
  const Eigen::Vector3d off_far = kOffAxis * (0.61 / 0.6);
  h.add("bottle_0/a/000001", {kOnAxis, kOffAxis}, {{0, 0, 0.61}, off_far});
  const EvalReport r = h.score();
  ASSERT_EQ(r.keypoints.size(), 2u);
  const double ray = std::sqrt(1 + 0.1 * 0.1 + 0.075 * 0.075);
  EXPECT_NEAR(r.keypoints[0].error_mm, 10.0, 1e-3);
  EXPECT_NEAR(r.keypoints[1].error_mm, 10.0 * ray, 1e-3);
  EXPECT_NEAR(r.overall.mae_mm, (10.0 + 10.0 * ray) / 2, 1e-3);
  EXPECT_NEAR(r.overall.disparity_px, 48 / 0.6 - 48 / 0.61, 1e-4);
  EXPECT_NEAR(r.overall.uv_px, 0, 1e-3);
  EXPECT_NEAR(r.keypoints[0].predicted_xyz.z(), 0.61, 1e-6);
  EXPECT_NEAR(r.keypoints[0].true_uvd.x(), kCx, 1e-4) << "image u: the crop's origin added back";
}

// (3, 4) px at the same disparity: 5 px image error, 5 px x z / fx = 7.5 mm in 3D.
TEST(Scorer, PixelOffsetGivesItsImageError) {
  Hand h;
  const Eigen::Vector3d shift(3 * 0.6 / kFx, 4 * 0.6 / kFx, 0);
  h.add("bottle_0/a/000001", {kOnAxis, kOffAxis}, {kOnAxis + shift, kOffAxis + shift});
  const MetricSummary m = h.score().overall;
  EXPECT_NEAR(m.uv_px, 5.0, 1e-3);
  EXPECT_NEAR(m.mae_mm, 7.5, 1e-3);
  EXPECT_NEAR(m.disparity_px, 0, 1e-4);
}

// Errors of 10, 25 and 150 mm (depth shifts on the axis) and one exact keypoint: <2 cm is 2 of
// 4; the AUC over 0-10 cm is the mean of max(0, 1 - e / 100 mm) = (0.9 + 0.75 + 0 + 1) / 4.
TEST(Scorer, Under2cmAndAucMatchHandComputedValues) {
  Hand h;
  h.add("bottle_0/a/000001", {kOnAxis, kOnAxis}, {{0, 0, 0.61}, {0, 0, 0.625}});
  h.add("mug_0/b/000001", {kOnAxis, kOnAxis}, {{0, 0, 0.75}, kOnAxis});
  const EvalReport r = h.score();
  EXPECT_NEAR(r.overall.mae_mm, (10 + 25 + 150 + 0) / 4.0, 1e-3);
  EXPECT_DOUBLE_EQ(r.overall.under_2cm, 0.5);
  EXPECT_NEAR(r.overall.auc_10cm, (0.9 + 0.75 + 0 + 1) / 4, 1e-3);
  // The tail, linear between the sorted errors 0, 10, 25, 150 (at 2.7 and 2.97 of 3 steps).
  EXPECT_NEAR(r.overall.p90_mm, 25 + 0.7 * 125, 1e-3);
  EXPECT_NEAR(r.overall.p99_mm, 25 + 0.97 * 125, 1e-3);
  const nlohmann::json j = report_json(r);
  EXPECT_NEAR(j["overall"]["p90_mm"].get<double>(), 112.5, 1e-3);
  ASSERT_EQ(j["errors_mm"].size(), 4u);
  EXPECT_NEAR(j["errors_mm"][2].get<double>(), 150, 1e-3) << "each keypoint's error, in the order scored";
  // Per labelled keypoint over the samples: keypoint 0 (10, 150), keypoint 1 (25, 0).
  ASSERT_EQ(j["keypoint_mae_mm"].size(), 2u);
  EXPECT_NEAR(j["keypoint_mae_mm"][0].get<double>(), 80, 1e-3);
  EXPECT_NEAR(j["keypoint_mae_mm"][1].get<double>(), 12.5, 1e-3);
  // Per object: each its own samples.
  ASSERT_EQ(r.objects.size(), 2u);
  EXPECT_NEAR(r.objects.at("bottle_0").mae_mm, 17.5, 1e-3);
  EXPECT_NEAR(r.objects.at("bottle_0").auc_10cm, (0.9 + 0.75) / 2, 1e-3);
  EXPECT_NEAR(r.objects.at("mug_0").mae_mm, 75, 1e-3);
  EXPECT_DOUBLE_EQ(r.objects.at("mug_0").under_2cm, 0.5);
  EXPECT_EQ(r.objects.at("mug_0").samples, 1);
}

// Two symmetric keypoints predicted in swapped order score as if in order; of two imperfect
// orders the one with the smaller summed error wins.
TEST(Scorer, SymmetricPermutationPicksTheBetterOrder) {
  Hand h;
  h.add("bottle_0/a/000001", {kOnAxis, kOffAxis}, {kOffAxis, kOnAxis});
  EXPECT_GT(h.score({{0, 1}}).overall.mae_mm, 50) << "in the given order the keypoints are far apart";
  EXPECT_NEAR(h.score({{0, 1}, {1, 0}}).overall.mae_mm, 0, 1e-3);

  Hand g;  // keypoint 0 predicted 10 mm off keypoint 1, keypoint 1 10 mm off keypoint 0
  g.add("bottle_0/a/000001", {kOnAxis, kOffAxis}, {kOffAxis + Eigen::Vector3d(0, 0, 0.01), {0, 0, 0.61}});
  const EvalReport r = g.score({{0, 1}, {1, 0}});
  EXPECT_NEAR(r.overall.mae_mm, 10, 1e-3);
  ASSERT_EQ(r.keypoints.size(), 2u);
  EXPECT_EQ(r.keypoints[0].keypoint, 0);
  EXPECT_NEAR((r.keypoints[0].true_xyz - kOnAxis).norm(), 0, 1e-6) << "sorted by labelled keypoint";
  EXPECT_NEAR((r.keypoints[0].predicted_xyz - Eigen::Vector3d(0, 0, 0.61)).norm(), 0, 1e-6);
}

// The spread of symmetric keypoints: labelled 2 cm apart in each sample; predicted 2 cm apart in
// one (swapped, which does not matter) and 0.5 cm in the other: (2 + 0.5) / (2 + 2).
TEST(Scorer, SymmetricSpreadIsPredictedOverLabelledDistance) {
  const Eigen::Vector3d a(-0.01, 0, 0.6), b(0.01, 0, 0.6), mid(0, 0, 0.6), d(0.0025, 0, 0);
  Hand h;
  h.add("cup_0/a/000001", {kOnAxis, a, b}, {kOnAxis, b, a});
  h.add("cup_0/a/000002", {kOnAxis, a, b}, {kOnAxis, mid - d, mid + d});
  const EvalReport r = h.score({{0, 1, 2}, {0, 2, 1}});
  EXPECT_NEAR(symmetric_spread(r, {1, 2}), 2.5 / 4, 1e-4);
  EXPECT_THROW(symmetric_spread(r, {1}), Error);
}

// The pair by its direction in the image: side by side (labelled in either order: 0 and 180
// degrees fold together) predicted as labelled, one above the other (100 degrees) collapsed onto its
// middle, one at 135 degrees half as far apart as labelled, one at 60 degrees predicted as far
// apart but turned to 30. Four 45-degree bins.
TEST(Scorer, SymmetricPairByDirectionInTheImage) {
  const double tilt = 10 * std::numbers::pi / 180;
  const Eigen::Vector3d mid(0, 0, 0.6), x(0.02, 0, 0), y = 0.02 * Eigen::Vector3d(-std::sin(tilt), std::cos(tilt), 0),
                                                       diag = Eigen::Vector3d(0.02, -0.02, 0) / std::sqrt(2.0);
  Hand h;
  h.add("cup_0/a/000001", {kOnAxis, mid - x, mid + x}, {kOnAxis, mid + x, mid - x});
  h.add("cup_0/a/000002", {kOnAxis, mid + x, mid - x}, {kOnAxis, mid + x, mid - x});
  h.add("cup_0/a/000003", {kOnAxis, mid - y, mid + y}, {kOnAxis, mid, mid});
  h.add("cup_0/a/000004", {kOnAxis, mid + diag, mid - diag}, {kOnAxis, mid + diag / 2, mid - diag / 2});
  auto at = [](double deg) -> Eigen::Vector3d {
    return 0.02 * Eigen::Vector3d(std::cos(deg * std::numbers::pi / 180), std::sin(deg * std::numbers::pi / 180), 0);
  };
  h.add("cup_0/a/000005", {kOnAxis, mid - at(60), mid + at(60)}, {kOnAxis, mid - at(30), mid + at(30)});
  const EvalReport r = h.score({{0, 1, 2}, {0, 2, 1}});
  const auto bins = symmetric_by_direction(r, {1, 2}, 4);
  ASSERT_EQ(bins.size(), 4u);
  EXPECT_EQ(bins[0].samples, 2);
  EXPECT_NEAR(bins[0].spread, 1, 1e-4);
  EXPECT_NEAR(bins[0].pair_mae_mm, 0, 1e-3);
  EXPECT_NEAR(bins[0].direction_error_deg, 0, 1e-3);
  EXPECT_EQ(bins[1].samples, 1);
  EXPECT_NEAR(bins[1].spread, 1, 1e-4);
  EXPECT_NEAR(bins[1].direction_error_deg, 30, 1e-3) << "turned from 60 to 30 degrees";
  EXPECT_EQ(bins[2].samples, 1) << "one above the other: 100 degrees";
  EXPECT_NEAR(bins[2].spread, 0, 1e-4);
  EXPECT_NEAR(bins[2].pair_mae_mm, 20, 1e-2);
  EXPECT_EQ(bins[3].samples, 1) << "(u, v) = (+, -) to (-, +) in an image whose v points down: 135 degrees";
  EXPECT_NEAR(bins[3].spread, 0.5, 1e-4);
  EXPECT_NEAR(bins[3].pair_mae_mm, 10, 1e-2);
  EXPECT_NEAR(bins[3].direction_error_deg, 0, 1e-3);
  EXPECT_NEAR(bins[3].to_deg, 180, 1e-9);
  EXPECT_THROW(symmetric_by_direction(r, {0, 1, 2}, 4), Error);
  EXPECT_THROW(symmetric_by_direction(r, {1, 2}, 0), Error);
}

// The baseline predicts the training set's mean crop target. Trained on frame 000001 of the real
// sample alone, it scores frame 000001 at zero and frame 000002 at the two frames' differences
// in crop (u, v) and disparity, taken here from the loader's labels.
std::vector<tod::HostBatch> batches(const tod::Dataset& d, const TrainConfig& c) {
  tod::LoaderOptions o;
  o.batch_size = 16;
  o.training = false;
  tod::Loader l(d, c, o);
  std::vector<tod::HostBatch> r;
  while (auto b = l.next()) r.push_back(*b);
  return r;
}

tod::Dataset frame(const tod::Dataset& all, std::size_t i) {
  tod::Dataset d = all;
  d.sequences.resize(1);
  d.sequences[0].frames = {all.sequences[0].frames.at(i)};
  return d;
}

TEST(Scorer, BaselineIsTheTrainingMean) {
  const tod::Dataset sample = tod::read_dataset({KEYPOSE_TEST_DATA "/tod_sample"});
  ASSERT_GE(sample.frame_count(), 2u);
  TrainConfig cfg;
  cfg.model.sym = {0};
  const tod::Dataset one = frame(sample, 0), two = frame(sample, 1);
  const int k = sample.sequences[0].params.num_kp;

  const MetricSummary self = evaluate_mean_baseline(one, one, cfg, k).overall;
  EXPECT_EQ(self.samples, 1);
  EXPECT_NEAR(self.mae_mm, 0, 1e-2);
  EXPECT_NEAR(self.uv_px, 0, 1e-3);

  const tod::HostBatch a = batches(one, cfg).at(0), b = batches(two, cfg).at(0);
  double uv = 0, disparity = 0;
  for (int j = 0; j < k; ++j) {
    const auto at = static_cast<std::size_t>(j) * 3;
    uv += std::hypot(a.uvd[at] - b.uvd[at], a.uvd[at + 1] - b.uvd[at + 1]) / k;
    disparity += std::abs(a.uvd[at + 2] - b.uvd[at + 2]) / k;
  }
  ASSERT_GT(uv, 0.05) << "the two frames' crops must differ for this check";
  const MetricSummary other = evaluate_mean_baseline(one, two, cfg, k).overall;
  EXPECT_NEAR(other.uv_px, uv, 1e-3);
  EXPECT_NEAR(other.disparity_px, disparity, 1e-3);
  EXPECT_GT(other.mae_mm, 0.5);

  // Trained on both, each frame is half the difference away.
  tod::Dataset both = one;
  both.sequences[0].frames.push_back(two.sequences[0].frames[0]);
  const MetricSummary half = evaluate_mean_baseline(both, both, cfg, k).overall;
  EXPECT_NEAR(half.disparity_px, disparity / 2, 1e-3);
  EXPECT_EQ(half.samples, 2);
}

}  // namespace
}  // namespace kp
