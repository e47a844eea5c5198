// The dataset's depth images, registered with the left image as the public release has them:
//   NNNNNN_Do.exr  the opaque twin's depth (the object replaced by an opaque copy, as the sensor saw it)
//   NNNNNN_Dt.exr  the sensor's depth of the transparent object itself (holes, the background
//                  through the glass)
// One channel of float32 metres (camera z, the left camera's frame), 0 where the sensor returned
// nothing. A file with more channels is read by its first.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <string>

namespace kp::tod {

enum class DepthSource { opaque, sensor };

const char* depth_source_name(DepthSource source);  // "opaque", "sensor"
std::optional<DepthSource> parse_depth_source(const std::string& name);

// <dir>/<id>_Do.exr or <dir>/<id>_Dt.exr.
std::filesystem::path depth_path(const std::filesystem::path& dir, const std::string& id, DepthSource source);

// CV_32F metres; not-a-number, infinite and non-positive values read as 0 (no return). Refused,
// naming the file: missing, not an image, not width x height.
cv::Mat read_depth(const std::filesystem::path& path, int width, int height);
// Written atomically as single-channel float32 OpenEXR.
void write_depth(const std::filesystem::path& path, const cv::Mat& metres);

}  // namespace kp::tod
