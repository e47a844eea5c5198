// Scoring keypoint predictions as the paper does: crops at the labelled centroid without dither,
// per keypoint the 3D error between predicted and labelled camera-frame points, the 2D (u, v)
// error and the disparity error in model-camera pixels; per object and overall the 3D mean
// absolute error (mm), the share of keypoints under 2 cm, and the area under the cumulative 3D
// error curve from 0 to 10 cm (1 = every keypoint exact). For a symmetric object each sample is
// scored in its best keypoint order.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "keypose/data/loader.h"
#include "keypose/model.h"

namespace kp {

// The AUC and the error curves cover 3D errors from 0 to this (the paper's 0-10 cm).
inline constexpr double kAucRangeMm = 100.0;

struct KeypointResult {
  std::string source;  // "<object>/<sequence>/<frame>"
  int sample = 0;      // running number of the scored sample (a frame may be scored in several crops)
  int keypoint = 0;
  Eigen::Vector3d predicted_uvd, true_uvd;  // model image px (u, v) and disparity
  Eigen::Vector3d predicted_xyz, true_xyz;  // left camera frame, metres
  double error_mm = 0, uv_px = 0, disparity_px = 0;
};

struct MetricSummary {
  int samples = 0, keypoints = 0;
  double mae_mm = 0, under_2cm = 0, auc_10cm = 0, uv_px = 0, disparity_px = 0;
  double p90_mm = 0, p99_mm = 0;  // the 3D error's tail: its 90th and 99th percentiles
};

struct EvalReport {
  MetricSummary overall;
  std::map<std::string, MetricSummary> objects;
  std::vector<MetricSummary> per_keypoint;  // by labelled keypoint (a symmetric pair's collapse shows there)
  std::vector<KeypointResult> keypoints;
  std::vector<std::string> dropped;  // frames the edge rule left out
  // Test-time mirroring: frames whose mirrored crop the edge rule refused, scored on one crop.
  std::vector<std::string> unmirrored;
  double ms_per_sample = 0;  // per frame scored, submit wall time of its forward passes
};

std::string object_of(const std::string& source);
MetricSummary summarize(const std::vector<KeypointResult>& r);
// Scores normalised predictions pred [n, K, 3] of a batch (best permutation per sample).
void score_batch(const tod::HostBatch& b, const std::vector<float>& pred, const ModelSpec& spec,
                 const std::vector<std::vector<int>>& perms, std::vector<KeypointResult>& out);
// One sample's keypoints in the order of the object's symmetries (perms) whose summed 3D error
// is least, appended to out as the next sample: result(j, label) gives predicted keypoint j
// against labelled keypoint `label` (source, uvd and xyz); the errors are computed here.
void add_best_order(const std::vector<std::vector<int>>& perms, int k, std::vector<KeypointResult>& out,
                    const std::function<KeypointResult(int j, int label)>& result);
void finish_report(EvalReport& r);

// Which crops to score. The paper's protocol (default): every frame once, at its labelled
// centroid. `jittered`: `samples` training-style crops (dither, rotation, photometric changes)
// drawn with `seed`, for data too small to hold out frames (tests, quick checks).
struct EvalCrops {
  bool jittered = false;
  int samples = 0;
  std::uint64_t seed = 0;
  // Test-time mirroring (centroid crops only): each frame is also predicted mirrored (the pair
  // swapped and flipped, as training mirrors it) and the two predictions are averaged in (u, v,
  // d), the mirrored one in the keypoint order of the object's symmetries closest to the other.
  // Twice the forward passes.
  bool mirror_average = false;
};

using BatchCallback = std::function<void(std::size_t done, std::size_t total)>;
EvalReport evaluate(Context& ctx, KeypointNetwork& model, const tod::Dataset& data, const TrainConfig& config,
                    int batch_size, const BatchCallback& progress = {}, const EvalCrops& crops = {});
// The baseline a model must beat: every sample predicted as the mean normalised target of the
// centroid crops of `train`.
EvalReport evaluate_mean_baseline(const tod::Dataset& train, const tod::Dataset& data, const TrainConfig& config,
                                  int num_kp, const EvalCrops& crops = {});

// The metrics per object and overall, each labelled keypoint's mean 3D error (keypoint_mae_mm: a
// symmetric pair's collapse shows there), and every keypoint's 3D error (errors_mm, in the order
// scored: what an error curve is drawn from).
nlohmann::json report_json(const EvalReport& r);

}  // namespace kp
