#include "keypose/data/targets.h"

#include <cmath>

#include "core/error.h"

namespace kp::tod {

Eigen::Matrix4d crop_to_camera(const CameraModel& camera, const CropWindow& crop) {
  Eigen::Matrix4d shift = Eigen::Matrix4d::Identity();
  shift(0, 3) = crop.left_x;
  shift(1, 3) = crop.top;
  return camera.Q() * shift;
}

SampleTargets make_targets(const View& left, const std::vector<View>& proj, const CropWindow& crop) {
  SampleTargets t;
  for (const auto& k : left.keypoints) {
    t.uvd.emplace_back(k.u - crop.left_x, k.v - crop.top, left.camera.disparity(k.z));
    t.visible.push_back(k.visible ? 1.0f : 0.0f);
  }
  t.crop_to_camera = crop_to_camera(left.camera, crop);
  t.to_world = invert_transform(left.world_to_camera);
  const std::size_t n = left.keypoints.size();
  for (int i = 0; i < kProjViews; ++i) {
    t.proj[i] = Eigen::Matrix4d::Identity();
    t.proj_uv[i].assign(n, Eigen::Vector2d::Zero());
    t.proj_visible[i].assign(n, 0.0f);
    if (i >= static_cast<int>(proj.size())) continue;
    const View& v = proj[static_cast<std::size_t>(i)];
    KP_REQUIRE(v.keypoints.size() == n, "projection target ", i, " has ", v.keypoints.size(),
               " keypoints, the frame has ", n);
    t.proj_valid[i] = true;
    t.proj[i] = v.camera.P() * v.world_to_camera;
    for (std::size_t k = 0; k < n; ++k) {
      t.proj_uv[i][k] = {v.keypoints[k].u, v.keypoints[k].v};
      t.proj_visible[i][k] = v.keypoints[k].visible ? 1.0f : 0.0f;
    }
  }
  return t;
}

std::vector<std::vector<int>> symmetric_permutations(int num_kp, const std::vector<int>& sym) {
  for (int s : sym) KP_REQUIRE(s >= 0 && s < num_kp, "sym: keypoint index ", s, " is outside [0, ", num_kp, ")");
  std::vector<int> identity(static_cast<std::size_t>(num_kp));
  for (int i = 0; i < num_kp; ++i) identity[static_cast<std::size_t>(i)] = i;
  std::vector<std::vector<int>> perms{identity};
  const std::size_t m = sym.size();
  for (std::size_t r = 1; r < m; ++r) {
    std::vector<int> p = identity;
    for (std::size_t j = 0; j < m; ++j) p[static_cast<std::size_t>(sym[j])] = sym[(j + r) % m];
    perms.push_back(p);
  }
  return perms;
}

const std::vector<int>& closest_permutation(const std::vector<std::vector<int>>& perms,
                                            const std::vector<Eigen::Vector3d>& points,
                                            const std::vector<Eigen::Vector3d>& reference) {
  KP_REQUIRE(!perms.empty() && points.size() == reference.size(), "closest_permutation: ", perms.size(), " orders, ",
             points.size(), " points against ", reference.size());
  const std::vector<int>* best = &perms.front();
  double best_sum = INFINITY;
  for (const auto& perm : perms) {
    double sum = 0;
    for (std::size_t j = 0; j < reference.size(); ++j)
      sum += (points[static_cast<std::size_t>(perm[j])] - reference[j]).norm();
    if (sum < best_sum) best_sum = sum, best = &perm;
  }
  return *best;
}

}  // namespace kp::tod
