#include "synth/trajectory.h"

#include <cmath>
#include <random>

#include "core/error.h"

namespace kp::synth {

Eigen::Matrix4d look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d up(0, 0, 1);
  if (std::abs(z.dot(up)) > 0.999) up = Eigen::Vector3d(0, 1, 0);
  Eigen::Vector3d y = -(up - up.dot(z) * z).normalized();  // image down
  Eigen::Vector3d x = y.cross(z);
  const double c = std::cos(roll), s = std::sin(roll);
  const Eigen::Vector3d xr = c * x + s * y, yr = -s * x + c * y;
  Eigen::Matrix3d r;
  r.row(0) = xr;
  r.row(1) = yr;
  r.row(2) = z;
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() = r;
  t.topRightCorner<3, 1>() = -r * eye;
  return t;
}

const std::vector<std::string>& camera_path_names() {
  static const std::vector<std::string> names{"capture", "top-down"};
  return names;
}

TrajectoryOptions camera_paths(const std::string& name, int frames) {
  TrajectoryOptions o;
  o.frames = frames;
  if (name == "top-down") return o;
  KP_REQUIRE(name == "capture", "camera paths '", name, "' unknown: use capture or top-down");
  o.min_elevation = 15;
  o.max_elevation = 50;
  o.min_distance = 0.55;
  o.max_distance = 1.0;
  o.min_azimuth = -75;
  o.max_azimuth = 75;
  o.roll_deg = 4;
  o.look_offset_m = 0.08;
  return o;
}

std::vector<Eigen::Matrix4d> robot_trajectory(const TrajectoryOptions& o, std::uint64_t seed,
                                              const Eigen::Vector3d& target) {
  KP_REQUIRE(o.frames >= 1 && o.frames <= 100000, "trajectory: frames ", o.frames, " must be 1..100000");
  KP_REQUIRE(o.min_distance > 0.05 && o.min_distance <= o.max_distance, "trajectory: distances ", o.min_distance, "..",
             o.max_distance, " m must satisfy 0.05 < min <= max");
  KP_REQUIRE(o.min_elevation >= 0 && o.min_elevation <= o.max_elevation && o.max_elevation <= 89.9,
             "trajectory: elevations ", o.min_elevation, "..", o.max_elevation, " deg must lie in [0, 90)");
  KP_REQUIRE(o.min_azimuth <= o.max_azimuth, "trajectory: azimuth ", o.min_azimuth, "..", o.max_azimuth, " is empty");
  std::mt19937_64 rng(seed * 7919 + 3);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> n(0, 1);
  const double pe = 2 * M_PI * u(rng), pd = 2 * M_PI * u(rng);
  const bool reverse = u(rng) < 0.5;
  // The scan's look-at offset from its own generator, so that paths without one stay as they were.
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  if (o.look_offset_m > 0) {
    std::mt19937_64 r2(seed * 104729 + 11);
    const double radius = o.look_offset_m * std::sqrt(u(r2)), angle = 2 * M_PI * u(r2);
    offset = radius * Eigen::Vector3d(std::cos(angle), std::sin(angle), 0);
  }
  std::vector<Eigen::Matrix4d> poses;
  for (int i = 0; i < o.frames; ++i) {
    const double t = o.frames > 1 ? static_cast<double>(i) / (o.frames - 1) : 0.5;
    const double sweep = 0.5 - 0.5 * std::cos(M_PI * (reverse ? 1 - t : t));  // 0 -> 1, slow at the ends
    const double az = (o.min_azimuth + (o.max_azimuth - o.min_azimuth) * sweep) * M_PI / 180;
    const double el =
        (o.min_elevation + (o.max_elevation - o.min_elevation) * (0.5 + 0.5 * std::sin(3 * M_PI * t + pe))) * M_PI /
        180;
    const double dist = o.min_distance + (o.max_distance - o.min_distance) * (0.5 + 0.5 * std::sin(2 * M_PI * t + pd));
    const Eigen::Vector3d look = target + offset + o.jitter_m * Eigen::Vector3d(n(rng), n(rng), 0.3 * n(rng));
    const Eigen::Vector3d eye =
        look + dist * Eigen::Vector3d(std::cos(el) * std::sin(az), -std::cos(el) * std::cos(az), std::sin(el));
    poses.push_back(look_at(eye, look, o.roll_deg * M_PI / 180 * n(rng)));
  }
  return poses;
}

}  // namespace kp::synth
