// Stereo camera geometry of the TOD data: intrinsics, the UVD <-> XYZ maps (Q and P), and the
// world/camera transforms. A rectified pair: the right camera is the left one shifted by the
// baseline along x, so disparity d = fx * b / z and rows match.
#pragma once

#include <Eigen/Dense>

namespace kp::tod {

struct CameraModel {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  double baseline = 0;  // metres
  int resx = 0, resy = 0;

  Eigen::Matrix3d K() const;
  // Q: [X Y Z W]^T = Q [u v d 1]^T, camera point (X, Y, Z)/W. Assumes fx = fy.
  Eigen::Matrix4d Q() const;
  // P: [u*w v*w d*w w]^T = P [X Y Z 1]^T with w = Z: the inverse of Q.
  Eigen::Matrix4d P() const;
  double disparity(double z) const { return fx * baseline / z; }
  Eigen::Vector3d uvd_to_xyz(const Eigen::Vector3d& uvd) const;
  Eigen::Vector3d xyz_to_uvd(const Eigen::Vector3d& xyz) const;
};

// Camera-to-world from a world-to-camera transform (rigid, or rigid with a mirrored axis).
Eigen::Matrix4d invert_transform(const Eigen::Matrix4d& world_to_camera);
// The right camera's world-to-camera from the left's: x translation minus the baseline.
Eigen::Matrix4d right_from_left(const Eigen::Matrix4d& left_world_to_camera, double baseline);
// A point through a 4x4 transform.
Eigen::Vector3d apply(const Eigen::Matrix4d& t, const Eigen::Vector3d& p);
// Rotation about the camera's x axis by `radians` (positive turns +y towards +z).
Eigen::Matrix3d rotation_x(double radians);

}  // namespace kp::tod
