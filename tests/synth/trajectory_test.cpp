// The camera paths: the capture paths hold the real sample's viewpoints (its frames' elevation
// and distance from the object, measured from their own transforms and labels), the top-down
// paths stay as they were, and an unknown name is refused.
#include "synth/trajectory.h"

#include <gtest/gtest.h>

#include <cmath>

#include "keypose/data/tod_io.h"

namespace kp::synth {
namespace {

struct Viewpoint {
  double elevation_deg, distance_m;
};

// The camera's elevation above the board plane (world z = 0, z up) and its distance from `target`.
Viewpoint viewpoint(const Eigen::Matrix4d& world_to_camera, const Eigen::Vector3d& target) {
  const Eigen::Matrix3d r = world_to_camera.topLeftCorner<3, 3>();
  const Eigen::Vector3d eye = -r.transpose() * world_to_camera.topRightCorner<3, 1>();
  const Eigen::Vector3d d = eye - target;
  return {std::asin(std::abs(d.z()) / d.norm()) * 180 / M_PI, d.norm()};
}

TEST(CameraPaths, CapturePathsHoldTheRealSamplesViewpoints) {
  const auto seq = tod::read_sequence(KEYPOSE_TEST_DATA "/tod_sample/bottle_0/texture_5_pose_0");
  ASSERT_EQ(seq.frames.size(), 3u);
  const TrajectoryOptions o = camera_paths("capture", 40);
  for (const auto& f : seq.frames) {
    const tod::View& v = f.left.kp_target;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < v.keypoints.size(); ++i) centroid += v.world_point(i);
    centroid /= static_cast<double>(v.keypoints.size());
    const Viewpoint real = viewpoint(v.world_to_camera, centroid);
    SCOPED_TRACE(testing::Message() << "frame " << f.id << ": " << real.elevation_deg << " deg, " << real.distance_m
                                    << " m");
    // Inside the drawn ranges with room on both sides: the paths are not fitted to one scan.
    EXPECT_GT(real.elevation_deg, o.min_elevation + 5);
    EXPECT_LT(real.elevation_deg, o.max_elevation - 5);
    EXPECT_GT(real.distance_m, o.min_distance + 0.1);
    EXPECT_LT(real.distance_m, o.max_distance - 0.1);
    // ... and outside the top-down paths' elevations, which is why they were added.
    EXPECT_LT(real.elevation_deg, camera_paths("top-down", 40).min_elevation);
  }
}

TEST(CameraPaths, EveryPoseStaysInsideItsRanges) {
  const Eigen::Vector3d target(0.1, 0.05, 0.02);
  for (const std::string name : {"capture", "top-down"}) {
    const TrajectoryOptions o = camera_paths(name, 30);
    double lowest = 90, highest = 0;
    for (std::uint64_t seed = 1; seed <= 40; ++seed)
      for (const auto& pose : robot_trajectory(o, seed, target)) {
        // The look-at point moves by the offset and the jitter: allow for both.
        const Viewpoint p = viewpoint(pose, target);
        const double slack_deg = (o.look_offset_m + 3 * o.jitter_m) / o.min_distance * 180 / M_PI;
        EXPECT_GE(p.elevation_deg, o.min_elevation - slack_deg) << name << " seed " << seed;
        EXPECT_LE(p.elevation_deg, o.max_elevation + slack_deg) << name << " seed " << seed;
        EXPECT_GE(p.distance_m, o.min_distance - o.look_offset_m - 3 * o.jitter_m) << name;
        EXPECT_LE(p.distance_m, o.max_distance + o.look_offset_m + 3 * o.jitter_m) << name;
        lowest = std::min(lowest, p.elevation_deg);
        highest = std::max(highest, p.elevation_deg);
      }
    // The paths use their whole range, not a corner of it.
    EXPECT_LT(lowest, o.min_elevation + 5) << name;
    EXPECT_GT(highest, o.max_elevation - 5) << name;
  }
}

TEST(CameraPaths, TopDownPathsAreTheEarlierDefaultsAndNamesAreChecked) {
  const TrajectoryOptions t = camera_paths("top-down", 12), d;
  EXPECT_EQ(t.frames, 12);
  EXPECT_EQ(t.min_elevation, d.min_elevation);
  EXPECT_EQ(t.max_distance, d.max_distance);
  EXPECT_EQ(t.look_offset_m, 0);
  // The offset moves the look-at point (drawn from its own generator, so top-down paths keep theirs).
  TrajectoryOptions offset = t;
  offset.look_offset_m = 0.05;
  const auto a = robot_trajectory(t, 3, Eigen::Vector3d::Zero()),
             b = robot_trajectory(offset, 3, Eigen::Vector3d::Zero());
  ASSERT_EQ(a.size(), b.size());
  EXPECT_GT((a[0] - b[0]).norm(), 1e-3) << "the offset moves the look-at point";
  try {
    camera_paths("orbit", 10);
    FAIL() << "an unknown name was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("'orbit' unknown: use capture or top-down"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace kp::synth
