// A batch of samples as flat host arrays (row-major, batch first), ready to upload as tensors.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "keypose/data/sample.h"

namespace kp::tod {

struct HostBatch {
  int size = 0, num_kp = 0, height = 0, width = 0;
  std::vector<float> images;               // [n, 6, h, w]: left RGB then right RGB, ImageNet-normalised
  std::vector<float> uvd;                  // [n, K, 3]: crop u, crop v, disparity
  std::vector<float> visible;              // [n, K]
  std::vector<float> crop_to_camera;       // [n, 4, 4]
  std::vector<float> to_world;             // [n, 4, 4]
  std::vector<float> proj;                 // [n, 5, 4, 4]
  std::vector<float> proj_valid;           // [n, 5]: 1 for a real view, 0 for padding
  std::vector<float> proj_uv;              // [n, 5, K, 2]
  std::vector<float> proj_visible;         // [n, 5, K]
  std::vector<float> crop_origin;          // [n, 3]: left crop x, right crop x, top y (model image px)
  std::vector<std::string> sources;        // "<object>/<sequence>/<frame>" per sample
  std::vector<float> negative;             // [n]: 1 for a crop away from the object (Sample::negative)
  std::vector<float> mask;                 // [n, h, w]: Sample::mask, when every sample has one; else empty
  int num_points = 0;                      // depth points per sample (Sample::points), when every sample has them
  std::vector<float> points;               // [n, P, 3]: left camera frame, metres
  std::vector<std::int32_t> point_pixels;  // [n, P]: crop pixel (row * w + column)
};

// ImageNet statistics (RGB) the reference normalises with.
inline constexpr float kImageMean[3] = {0.485f, 0.456f, 0.406f};
inline constexpr float kImageStd[3] = {0.229f, 0.224f, 0.225f};

// Writes the 6 normalised planes of one stereo crop pair (BGR 8-bit in) to dst.
void write_input_planes(const cv::Mat& left, const cv::Mat& right, float* dst);

HostBatch assemble_batch(const std::vector<Sample>& samples);
// One sample's depth points appended to b.points and b.point_pixels (all samples have as many).
void append_points(HostBatch& b, const std::vector<Eigen::Vector3f>& points, const std::vector<int>& pixels);

}  // namespace kp::tod
