// The shared geometry: projection, camera centres, farthest-point sampling, on cases worked by hand.
#include "core/geometry.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace kp {
namespace {

struct Cam {
  double fx, fy, cx, cy;
};

TEST(Geometry, ProjectIsThePinholeModel) {
  const Eigen::Vector2d uv = project(Cam{400, 300, 320, 240}, Eigen::Vector3d(0.1, -0.2, 2.0));
  EXPECT_DOUBLE_EQ(uv.x(), 400 * 0.05 + 320);
  EXPECT_DOUBLE_EQ(uv.y(), 300 * -0.1 + 240);
}

TEST(Geometry, CameraCentreMapsToTheOrigin) {
  Eigen::Matrix4d w2c = Eigen::Matrix4d::Identity();
  w2c.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  w2c.topRightCorner<3, 1>() = Eigen::Vector3d(0.3, -1.0, 2.5);
  const Eigen::Vector3d c = camera_centre(w2c);
  EXPECT_LT((w2c.topLeftCorner<3, 3>() * c + w2c.topRightCorner<3, 1>()).norm(), 1e-12);
}

std::vector<Eigen::Vector3d> line(int n) {
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < n; ++i) p.emplace_back(i, 0, 0);
  return p;
}

TEST(Geometry, FarthestPointSamplingSpreadsThePoints) {
  // On 0..10: from 0 the far end, then the middle, then the quarter points (ties: the lower index).
  EXPECT_EQ(farthest_point_sampling(line(11), 0, 5), (std::vector<std::size_t>{0, 10, 5, 2, 7}));
  EXPECT_EQ(farthest_point_sampling(line(11), 5, 3), (std::vector<std::size_t>{5, 0, 10}));
}

TEST(Geometry, FarthestPointSamplingKeepsToTheAllowedPoints) {
  std::vector<bool> allowed(11, true);
  allowed[10] = allowed[9] = false;
  EXPECT_EQ(farthest_point_sampling(line(11), 0, 3, allowed), (std::vector<std::size_t>{0, 8, 4}));
  // Fewer allowed points than asked for: every allowed one, once.
  std::vector<bool> two(11, false);
  two[3] = two[6] = true;
  EXPECT_EQ(farthest_point_sampling(line(11), 0, 8, two), (std::vector<std::size_t>{0, 6, 3}));
  // Duplicate positions are not picked twice.
  EXPECT_EQ(farthest_point_sampling({Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()}, 0, 5).size(), 2u);
}

TEST(Geometry, FarthestPointSamplingRejectsBadArguments) {
  EXPECT_THROW(farthest_point_sampling(line(3), 3, 2), Error);
  EXPECT_THROW(farthest_point_sampling(line(3), 0, 2, std::vector<bool>(2, true)), Error);
}

}  // namespace
}  // namespace kp
