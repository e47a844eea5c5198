// Step 6, mc: the paper's Monte Carlo study of the label error. For a scan's geometry (camera
// poses, visible tags, keypoints), each trial perturbs the tag corners and the clicks with
// Gaussian pixel noise, re-estimates the poses of the clicked views by PnP and the keypoints by
// triangulation, and records the 3D error. Noise is given as the RMS error per pixel coordinate
// (the paper's 1.21 px for poses, 2.28 px for clicks), the sd of the Gaussian added to each u
// and v; with these, 4-6 views of a scan 0.45-1 m away land at the paper's 3.4 mm.
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <vector>

#include "keypose/data/geometry.h"
#include "tags/board.h"

namespace kp::label {

struct McView {
  Eigen::Matrix4d world_to_left;  // taken as the truth
  std::vector<int> tag_ids;       // tags seen in the view
};

struct McOptions {
  double corner_rms_px = 1.21, click_rms_px = 2.28;
  int trials = 10000;
  std::uint64_t seed = 1;
  int threads = 0;
  std::function<void(int done, int total)> progress;
};

struct McResult {
  std::vector<double> errors_mm;  // per trial and keypoint
  double rmse_mm = 0, mean_mm = 0;
  double p50 = 0, p90 = 0, p95 = 0, p99 = 0, max_mm = 0;
  int failed = 0;  // trials where a pose could not be estimated
};

McResult monte_carlo(const Board& board, const tod::CameraModel& camera, const std::vector<McView>& views,
                     const std::vector<Eigen::Vector3d>& keypoints, const McOptions& options);

nlohmann::json report_json(const McResult& r, const McOptions& o, int views);
// A text histogram of the errors, `bins` rows.
std::string histogram(const McResult& r, int bins = 12);

}  // namespace kp::label
