// 2D keypoint clicks on a few views of a scan (clicks.json), written by the labeling page
// (`keypose label serve`), by hand, or by `keypose synth`:
//   {"format": "keypose-clicks", "version": 1, "keypoints": 2,
//    "views": [{"frame": "000012", "image": "left", "points": [[u, v], null]}]}
// A null point is a keypoint not visible (skipped) in that view. Pixels in OpenCV's convention
// (centre of the top-left pixel at 0, 0).
#pragma once

#include <Eigen/Dense>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "labeling/scan_input.h"

namespace kp::label {

struct ClickView {
  std::string frame;
  bool right = false;  // clicked in the right image
  std::vector<std::optional<Eigen::Vector2d>> points;
};

struct Clicks {
  int keypoints = 0;
  std::vector<ClickView> views;
};

Clicks read_clicks(const std::filesystem::path& json);
void write_clicks(const std::filesystem::path& json, const Clicks& c);  // atomically
// The same format in memory; `where` names the source in errors (a file, a request).
Clicks clicks_from_json(const nlohmann::json& j, const std::string& where);
nlohmann::json clicks_json(const Clicks& c);
// The clicks belong to this scan: some of their frames are in it and every point lies inside its
// images; otherwise kp::Error naming `json` and the scan (the clicks of another scan or camera).
void check_clicks_fit_scan(const Clicks& c, const ScanInput& scan, const std::filesystem::path& json);

}  // namespace kp::label
