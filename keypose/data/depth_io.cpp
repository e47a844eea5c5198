#include "keypose/data/depth_io.h"

#include <cmath>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "keypose/data/image_io.h"
#include "keypose/data/tod_io.h"

namespace kp::tod {

const char* depth_source_name(DepthSource source) { return source == DepthSource::opaque ? "opaque" : "sensor"; }

std::optional<DepthSource> parse_depth_source(const std::string& name) {
  if (name == "opaque") return DepthSource::opaque;
  if (name == "sensor") return DepthSource::sensor;
  return std::nullopt;
}

std::filesystem::path depth_path(const std::filesystem::path& dir, const std::string& id, DepthSource source) {
  return dir / (id + (source == DepthSource::opaque ? "_Do.exr" : "_Dt.exr"));
}

cv::Mat read_depth(const std::filesystem::path& path, int width, int height) {
  const std::string what = "the depth image";
  cv::Mat m = read_image(path, ImageMode::unchanged, what);
  if (m.channels() > 1) cv::extractChannel(m, m, 0);
  KP_REQUIRE(m.depth() == CV_32F || m.depth() == CV_16F || m.depth() == CV_64F, path.string(), ": ", what,
             " is not floating point (metres); its pixel type is ", cv::typeToString(m.type()));
  KP_REQUIRE(m.cols == width && m.rows == height, path.string(), ": ", what, " is ", m.cols, "x", m.rows, ", not the ",
             width, "x", height, " of its left image");
  cv::Mat out;
  m.convertTo(out, CV_32F);
  for (int y = 0; y < out.rows; ++y) {
    float* row = out.ptr<float>(y);
    for (int x = 0; x < out.cols; ++x)
      if (!std::isfinite(row[x]) || row[x] <= 0) row[x] = 0;
  }
  return out;
}

void write_depth(const std::filesystem::path& path, const cv::Mat& metres) {
  KP_REQUIRE(metres.type() == CV_32FC1, path.string(), ": a depth image is one channel of float metres, not ",
             cv::typeToString(metres.type()));
  write_image(path, metres);
}

}  // namespace kp::tod
