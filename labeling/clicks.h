// 2D keypoint clicks on a few views of a scan (clicks.json), written by `keypose label annotate`,
// by hand, or by `keypose synth`:
//   {"format": "keypose-clicks", "version": 1, "keypoints": 2,
//    "views": [{"frame": "000012", "image": "left", "points": [[u, v], null]}]}
// A null point is a keypoint not visible (skipped) in that view. Pixels in OpenCV's convention
// (centre of the top-left pixel at 0, 0).
#pragma once

#include <Eigen/Dense>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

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
void write_clicks(const std::filesystem::path& json, const Clicks& c);

}  // namespace kp::label
