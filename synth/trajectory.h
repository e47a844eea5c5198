// Robot-like camera paths around the board: the camera sweeps in azimuth while its elevation
// and distance rise and fall smoothly, always looking at (near) the board centre, with small
// per-frame jitter. Poses are world-to-camera of the left camera (x right, y down, z forward).
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <vector>

namespace kp::synth {

struct TrajectoryOptions {
  int frames = 80;
  double min_distance = 0.45, max_distance = 1.0;  // metres from the look-at point
  double min_elevation = 30, max_elevation = 70;   // degrees above the board
  double min_azimuth = -60, max_azimuth = 60;      // degrees; 0: from the board's -y side
  double jitter_m = 0.01, roll_deg = 2;            // per-frame look-at jitter and roll
};

std::vector<Eigen::Matrix4d> robot_trajectory(const TrajectoryOptions& o, std::uint64_t seed,
                                              const Eigen::Vector3d& target);

// World-to-camera for a camera at `eye` looking at `target` with world +z up in the image.
Eigen::Matrix4d look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll_rad = 0);

}  // namespace kp::synth
