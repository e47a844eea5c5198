// The small geometry every module shares: a pinhole projection, a camera's centre, and
// farthest-point sampling (how both the labeler and the synthesiser pick well-spread views).
#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/Dense>

namespace kp {

// A camera-frame point to pixels, for any camera with fx, fy, cx, cy (z > 0 is the caller's care).
template <class Camera>
Eigen::Vector2d project(const Camera& c, const Eigen::Vector3d& p) {
  return {c.fx * p.x() / p.z() + c.cx, c.fy * p.y() / p.z() + c.cy};
}

// The camera's position in the world, from its world-to-camera transform (rigid).
Eigen::Vector3d camera_centre(const Eigen::Matrix4d& world_to_camera);

// Greedy farthest-point sampling: starts at `first`, then adds the allowed point farthest from all
// chosen so far, until `count` points are chosen or no allowed point is left. Returns indices in
// the order chosen, `first` at the front. Ties go to the lower index. allowed empty: all allowed.
std::vector<std::size_t> farthest_point_sampling(const std::vector<Eigen::Vector3d>& points, std::size_t first,
                                                 std::size_t count, const std::vector<bool>& allowed = {});

// The views to click, as `keypose label select` picks them and the synthesiser simulates them:
// `count` of the camera centres, starting at the allowed one nearest to the allowed centres'
// mean, then farthest-point sampling among the allowed.
std::vector<std::size_t> views_to_click(const std::vector<Eigen::Vector3d>& centres, std::size_t count,
                                        const std::vector<bool>& allowed = {});

}  // namespace kp
