// Step 7, warp-depth: a depth image from a separate RGB-D camera brought into a stereo view's
// left image. The depth image is undistorted (nearest-neighbour remap, depth values are not
// interpolated across edges), the stereo frame nearest to the depth camera is chosen (the one whose
// left camera is closest at two points 1 m ahead of and behind the depth camera), each depth
// pixel is taken through depth camera -> world -> left camera and splatted over its footprint
// with a z-buffer (nearest surface wins), and small holes are filled from their neighbours.
// Depth PNGs are 16-bit millimetres, 0 = no depth.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>

#include "labeling/detect.h"

namespace kp::label {

struct DepthCameraModel {
  tod::CameraModel camera;  // fx, fy, cx, cy, resx, resy
  cv::Mat distortion;       // OpenCV k1 k2 p1 p2 [k3]; empty: none
};

// camera.json as keypose synth writes it (fx, fy, cx, cy, resx, resy, optional "distortion").
DepthCameraModel read_depth_camera(const std::filesystem::path& json);

cv::Mat undistort_depth(const cv::Mat& depth_mm, const DepthCameraModel& cam);

// The posed frame whose left camera is nearest to a camera at world_to_depth (two-point test).
std::string nearest_view(const DetectReport& poses, const Eigen::Matrix4d& world_to_depth,
                         double* distance_m = nullptr);

// Forward warp of an (undistorted) depth image into a camera at depth_to_target (the chained
// transform), at `target`'s size; fill: largest hole (px) to fill, 0 for none.
cv::Mat warp_depth(const cv::Mat& depth_mm, const tod::CameraModel& depth_camera,
                   const Eigen::Matrix4d& depth_to_target, const tod::CameraModel& target, int fill = 2);

}  // namespace kp::label
