// Step 1, detect: AprilTags in every left and right image (libapriltag, decimation 1, edge
// refinement, its corners moved by -0.5 px to OpenCV's pixel-centre convention), the board's
// pose per camera by PnP over all detected corners (a pose per tag by IPPE as RANSAC hypotheses,
// the consensus re-estimated, Levenberg-Marquardt refinement), and optionally one joint
// refinement of the left pose from
// both images through the known baseline. Frames with fewer than min_tags tags in the left image
// are rejected and listed.
#pragma once

#include <array>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>

#include "labeling/scan_input.h"
#include "tags/board.h"
#include "tags/tag_family.h"

struct apriltag_detector;

namespace kp::label {

struct TagObservation {
  int id = 0;
  std::array<Eigen::Vector2d, 4> corners;  // detector order, OpenCV pixel convention
};

// One libapriltag detector (not thread-safe: one per thread).
class TagDetector {
 public:
  explicit TagDetector(const std::string& family);
  ~TagDetector();
  TagDetector(const TagDetector&) = delete;
  TagDetector& operator=(const TagDetector&) = delete;
  std::vector<TagObservation> detect(const cv::Mat& gray) const;

 private:
  TagFamily family_;
  apriltag_detector* det_ = nullptr;
};

struct CameraPose {
  bool ok = false;
  Eigen::Matrix4d world_to_camera = Eigen::Matrix4d::Identity();
  double rmse_px = 0;  // corner reprojection RMSE (2D distance) over the inliers
  int corners = 0, inliers = 0;
};

// The board pose from one camera's detections of board tags (others are ignored); ransac_px <= 0
// trusts every corner (no RANSAC).
CameraPose board_pose(const Board& board, const std::vector<TagObservation>& tags, const tod::CameraModel& camera,
                      double ransac_px = 3.0);

struct FramePoses {
  std::string id;
  std::vector<TagObservation> left_tags, right_tags;  // board tags only
  CameraPose left, right;                             // per-camera PnP
  bool ok = false;                                    // posed (the left pose below is the frame's pose)
  Eigen::Matrix4d world_to_left = Eigen::Matrix4d::Identity();
  double rmse_px = 0;    // of the frame's pose over the corners it used
  std::string rejected;  // why not ok
};

struct DetectOptions {
  int min_tags = 3;
  bool stereo = true;  // refine the left pose jointly with the right image's corners
  double ransac_px = 3.0;
  int threads = 0;
  std::function<void(int done, int total)> progress;
};

// The board check, before any click is used. The stereo scale measured from the tags may be this
// far from 1 (synthetic scans: within 0.0004; a board printed at 97 % of its file, as "fit to
// page" prints, is 0.03 off and would put every label about 3 % too near): beyond it the scan is
// refused with the factor to correct the board file by.
inline constexpr double kMaxStereoScaleError = 0.03;
// The mean corner RMSE of the posed frames may be at most this (synthetic scans 0.1-0.2 px, the
// paper's real scans 1.2 px; a board file 10 % off gives 3.3 px).
inline constexpr double kMaxCornerRmsePx = 2.5;

struct DetectReport {
  std::vector<FramePoses> frames;
  // The distance between the two cameras posed independently from the tags over the calibrated
  // baseline (median over frames; none if fewer than 3 frames have both poses). Not 1: the
  // board is printed at another scale than its file says.
  std::optional<double> stereo_scale;
  double rmse_mean = 0, rmse_std = 0;  // over posed frames
  double seconds = 0;
  int posed() const;
  const FramePoses* find(const std::string& id) const;
};

// Throws kp::Error when an image cannot be read (naming it), or when no board tag is seen in
// any frame (naming the ids that were seen: a wrong board file?).
DetectReport detect_scan(const ScanInput& scan, const Board& board, const DetectOptions& options);

// Joint left+right refinement of a left pose (Ceres, Huber loss), right = left shifted by the
// baseline; returns the RMSE over all corners used.
double refine_stereo(const Board& board, const std::vector<TagObservation>& left,
                     const std::vector<TagObservation>& right, const tod::CameraModel& camera,
                     Eigen::Matrix4d& world_to_left);

nlohmann::json report_json(const DetectReport& r, const ScanInput& scan);
DetectReport report_from_json(const nlohmann::json& j, const std::string& where);

}  // namespace kp::label
