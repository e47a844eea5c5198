// CAD keypoint files of the public release (tod_objects/*.obj): the object's surface points
// (object "mesh") and, per keypoint, a 2 mm cube (objects "kp.000", "kp.001", ...), in metres in
// the object frame; and the object's 6D pose from keypoints seen in a camera.
#pragma once

#include <Eigen/Dense>
#include <filesystem>
#include <string>
#include <vector>

namespace kp {

struct CadModel {
  std::string name;
  std::vector<Eigen::Vector3d> surface;
  std::vector<Eigen::Vector3d> keypoints;  // cube centres, in kp.NNN order
};

CadModel read_cad(const std::filesystem::path& obj);

struct Pose {
  Eigen::Matrix4d object_to_camera = Eigen::Matrix4d::Identity();
  double rms_m = 0;         // keypoint residual after the fit
  bool determined = false;  // false with fewer than 3 non-collinear keypoints: the rotation about
                            // their line is then arbitrary (the fit picks the smallest rotation)
};

// Orthogonal Procrustes (rotation and translation, no scale) from the CAD keypoints to
// camera-frame points, by Eigen's Umeyama solution.
Pose fit_pose(const CadModel& cad, const std::vector<Eigen::Vector3d>& camera_points);

}  // namespace kp
