// Step 4, triangulate: each keypoint from its clicks in the posed views. A linear (DLT) point
// starts Ceres, which minimises the reprojection error with a Cauchy loss (scale 2 px); the
// covariance of the solution, scaled by the residual variance, gives the 3D uncertainty.
// RMSE of a keypoint: sqrt(mean over its views of the squared 2D distance between the click and
// the projected point). A scan is rejected when any keypoint's RMSE exceeds the threshold; the
// report names that keypoint and its worst view.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "labeling/clicks.h"
#include "labeling/detect.h"

namespace kp::label {

struct ViewResidual {
  std::string frame;
  bool right = false;
  double residual_px = 0;
};

struct KeypointEstimate {
  int index = 0;
  bool ok = false;  // triangulated (2 or more views with poses)
  Eigen::Vector3d world = Eigen::Vector3d::Zero();
  double rmse_px = 0;
  Eigen::Vector3d sigma_mm = Eigen::Vector3d::Zero();  // 1-sigma along world x, y, z
  double sigma_max_mm = 0;                             // along the least certain direction
  std::vector<ViewResidual> views;
  std::string problem;  // when not ok
};

struct TriangulateReport {
  std::vector<KeypointEstimate> keypoints;
  double threshold_px = 5;
  bool accepted = false;
  std::string rejection;             // the offending keypoint and view
  std::vector<std::string> unposed;  // clicked frames without a pose (their clicks were not used)
};

// Observation of one keypoint: a click and the camera that made it.
struct Observation {
  Eigen::Matrix4d world_to_camera;
  Eigen::Vector2d pixel;
};
// A world point in the image of the camera at `world_to_camera` (pixels, OpenCV's convention).
Eigen::Vector2d project_world(const tod::CameraModel& camera, const Eigen::Matrix4d& world_to_camera,
                              const Eigen::Vector3d& world);
// One point from >= 2 observations (DLT then Ceres); `residuals` gets each view's error.
Eigen::Vector3d triangulate_point(const std::vector<Observation>& obs, const tod::CameraModel& camera,
                                  std::vector<double>* residuals = nullptr, Eigen::Matrix3d* covariance = nullptr);

TriangulateReport triangulate(const Clicks& clicks, const DetectReport& poses, const tod::CameraModel& camera,
                              double threshold_px = 5.0);

nlohmann::json report_json(const TriangulateReport& r);
TriangulateReport triangulate_from_json(const nlohmann::json& j, const std::string& where);

}  // namespace kp::label
