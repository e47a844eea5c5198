// What a training sample is scored against, in the units the network predicts: keypoints as
// (u, v) in crop pixels and d, the disparity in the model camera (fx * b / z; crops do not change
// it). The projection targets give, for up to 5 other views, the matrix taking a world point to
// that view's (u, v, d) and the keypoints labelled there.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <vector>

#include "keypose/data/crop.h"
#include "keypose/data/tod_io.h"

namespace kp::tod {

inline constexpr int kProjViews = 5;

struct SampleTargets {
  std::vector<Eigen::Vector3d> uvd;  // per keypoint: crop u, crop v, disparity
  std::vector<float> visible;
  // Crop (u, v, d, 1) -> homogeneous left-camera point: Q of the model camera after the crop shift.
  Eigen::Matrix4d crop_to_camera = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d to_world = Eigen::Matrix4d::Identity();  // left camera -> world
  // World -> homogeneous (u, v, d) in view i: P_i * world_to_camera_i. Slots past the frame's
  // proj_targets are padding: proj_valid false, matrices identity, labels zero.
  std::array<Eigen::Matrix4d, kProjViews> proj{};
  std::array<bool, kProjViews> proj_valid{};
  std::array<std::vector<Eigen::Vector2d>, kProjViews> proj_uv;  // per keypoint, full model image px
  std::array<std::vector<float>, kProjViews> proj_visible;
};

// Crop (u, v, d, 1) -> homogeneous camera point for a left crop of `camera`'s image.
Eigen::Matrix4d crop_to_camera(const CameraModel& camera, const CropWindow& crop);

// left: the left view (model camera, after augmentation); proj: the other views.
SampleTargets make_targets(const View& left, const std::vector<View>& proj, const CropWindow& crop);

// Orders of the keypoints that score equally for a symmetric object: the identity plus every
// cyclic rotation of the keypoints listed in `sym` (a list of fewer than two indices: identity
// only). Throws on an index outside [0, num_kp).
std::vector<std::vector<int>> symmetric_permutations(int num_kp, const std::vector<int>& sym);
// The order p among `perms` that puts `points` closest to `reference`: the least sum over j of
// |points[p[j]] - reference[j]| (the same keypoints of two predictions of one symmetric object).
const std::vector<int>& closest_permutation(const std::vector<std::vector<int>>& perms,
                                            const std::vector<Eigen::Vector3d>& points,
                                            const std::vector<Eigen::Vector3d>& reference);

}  // namespace kp::tod
