// Robot-like camera paths around the board: the camera sweeps in azimuth while its elevation
// and distance rise and fall smoothly, always looking at (near) the board centre, with small
// per-frame jitter. Poses are world-to-camera of the left camera (x right, y down, z forward).
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <string>
#include <vector>

namespace kp::synth {

struct TrajectoryOptions {
  int frames = 80;
  double min_distance = 0.45, max_distance = 1.0;  // metres from the look-at point
  double min_elevation = 30, max_elevation = 70;   // degrees above the board
  double min_azimuth = -60, max_azimuth = 60;      // degrees; 0: from the board's -y side
  double jitter_m = 0.01, roll_deg = 2;            // per-frame look-at jitter and roll
  double look_offset_m = 0;                        // the look-at point this far (at most) off the object, per scan
};

// The camera paths a scan can take (`--camera-paths`):
//   capture   as the public dataset was captured: low around the table (the real sample's frames
//             are 0.77-0.82 m from the bottle at about 27 degrees above the board, the board at a
//             grazing angle, walls behind), drawn wide enough to hold that and much else:
//             15-50 degrees, 0.55-1.0 m, azimuth +-75 degrees, roll sd 4 degrees, the object up to
//             8 cm off the line of sight (off the image centre);
//   top-down  looking down at the whole board: 30-70 degrees, 0.45-1.0 m: the default (the single
//             scan's, whose labeling needs 3 tags in view, and the corpus's: capture paths train
//             worse models for the synthetic held-out sets and the real frames, BENCHMARKS.md).
inline constexpr const char* kDefaultCameraPaths = "top-down";
TrajectoryOptions camera_paths(const std::string& name, int frames);
const std::vector<std::string>& camera_path_names();

std::vector<Eigen::Matrix4d> robot_trajectory(const TrajectoryOptions& o, std::uint64_t seed,
                                              const Eigen::Vector3d& target);

// World-to-camera for a camera at `eye` looking at `target` with world +z up in the image.
Eigen::Matrix4d look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll_rad = 0);

}  // namespace kp::synth
