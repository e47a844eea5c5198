#include "labeling/warp_depth.h"

#include <cmath>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/geometry.h"
#include "core/json_yaml.h"
#include "labeling/select.h"

namespace kp::label {

DepthCameraModel read_depth_camera(const std::filesystem::path& path) {
  const nlohmann::json j = read_json_file(path, "the depth camera file");
  DepthCameraModel m;
  try {
    m.camera.fx = j.at("fx");
    m.camera.fy = j.at("fy");
    m.camera.cx = j.at("cx");
    m.camera.cy = j.at("cy");
    m.camera.resx = static_cast<int>(json_int(j, "resx", path.string(), 1, 1 << 16));
    m.camera.resy = static_cast<int>(json_int(j, "resy", path.string(), 1, 1 << 16));
    if (j.contains("distortion")) {
      const auto d = j.at("distortion").get<std::vector<double>>();
      KP_REQUIRE(d.size() == 4 || d.size() == 5 || d.size() == 8, path.string(),
                 ": distortion needs 4, 5 or 8 coefficients");
      m.distortion = cv::Mat(d, true).reshape(1, 1);
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(detail::concat(path.string(), ": malformed depth camera file (", e.what(), ")"));
  }
  KP_REQUIRE(m.camera.fx > 0 && m.camera.fy > 0 && m.camera.resx > 0 && m.camera.resy > 0, path.string(),
             ": the depth camera needs positive fx, fy and resolution");
  return m;
}

cv::Mat undistort_depth(const cv::Mat& depth, const DepthCameraModel& m) {
  KP_REQUIRE(depth.type() == CV_16UC1, "depth image: expected 16-bit single-channel millimetres");
  KP_REQUIRE(depth.cols == m.camera.resx && depth.rows == m.camera.resy, "depth image: ", depth.cols, "x", depth.rows,
             " differs from the depth camera's ", m.camera.resx, "x", m.camera.resy);
  if (m.distortion.empty() || cv::countNonZero(m.distortion) == 0) return depth.clone();
  const cv::Mat k = (cv::Mat_<double>(3, 3) << m.camera.fx, 0, m.camera.cx, 0, m.camera.fy, m.camera.cy, 0, 0, 1);
  cv::Mat map1, map2, out;
  cv::initUndistortRectifyMap(k, m.distortion, cv::Mat(), k, depth.size(), CV_32FC1, map1, map2);
  cv::remap(depth, out, map1, map2, cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
  return out;
}

std::string nearest_view(const DetectReport& poses, const Eigen::Matrix4d& w2d, double* distance) {
  const Eigen::Matrix4d d2w = tod::invert_transform(w2d);
  const Eigen::Vector3d ahead = tod::apply(d2w, {0, 0, 1}), behind = tod::apply(d2w, {0, 0, -1});
  std::string best;
  double best_d = 1e30;
  for (const auto& f : poses.frames) {
    if (!f.ok) continue;
    const Eigen::Matrix4d l2w = tod::invert_transform(f.world_to_left);
    const double d = (tod::apply(l2w, {0, 0, 1}) - ahead).norm() + (tod::apply(l2w, {0, 0, -1}) - behind).norm();
    if (d < best_d) {
      best_d = d;
      best = f.id;
    }
  }
  KP_REQUIRE(!best.empty(), "warp-depth: no posed stereo frame to warp into");
  if (distance) *distance = best_d;
  return best;
}

cv::Mat warp_depth(const cv::Mat& depth, const tod::CameraModel& dc, const Eigen::Matrix4d& d2t,
                   const tod::CameraModel& t, int fill) {
  KP_REQUIRE(depth.type() == CV_16UC1, "warp-depth: expected a 16-bit depth image in millimetres");
  cv::Mat z(t.resy, t.resx, CV_32F, cv::Scalar(0));
  const Eigen::Matrix3d r = d2t.topLeftCorner<3, 3>();
  const Eigen::Vector3d tr = d2t.topRightCorner<3, 1>();
  // Footprint of a depth pixel in the target, at equal depth: the focal length ratio.
  const double scale = std::max(t.fx / dc.fx, t.fy / dc.fy);
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u) {
      const std::uint16_t mm = depth.at<std::uint16_t>(v, u);
      if (!mm) continue;
      const double zd = mm / 1000.0;
      const Eigen::Vector3d p = r * Eigen::Vector3d((u - dc.cx) / dc.fx * zd, (v - dc.cy) / dc.fy * zd, zd) + tr;
      if (p.z() <= 0) continue;
      const Eigen::Vector2d xy = project(t, p);
      const double x = xy.x(), y = xy.y();
      const double half = 0.5 * scale * zd / p.z();
      const int x0 = static_cast<int>(std::floor(x - half + 0.5)), x1 = static_cast<int>(std::floor(x + half + 0.5));
      const int y0 = static_cast<int>(std::floor(y - half + 0.5)), y1 = static_cast<int>(std::floor(y + half + 0.5));
      for (int yy = std::max(0, y0); yy <= std::min(t.resy - 1, y1); ++yy)
        for (int xx = std::max(0, x0); xx <= std::min(t.resx - 1, x1); ++xx) {
          float& cell = z.at<float>(yy, xx);
          if (cell == 0 || p.z() < cell) cell = static_cast<float>(p.z());  // z-buffer: the nearest surface
        }
    }
  // Holes up to `fill` px: the nearest valid depth in the neighbourhood (min over valid).
  for (int pass = 0; pass < fill; ++pass) {
    cv::Mat valid = z > 0, big, filled = z.clone();
    cv::Mat inv = z.clone();
    inv.setTo(1e9, ~valid);
    cv::erode(inv, big, cv::Mat());  // min of the 3x3 neighbourhood
    for (int y = 0; y < z.rows; ++y)
      for (int x = 0; x < z.cols; ++x)
        if (z.at<float>(y, x) == 0 && big.at<float>(y, x) < 1e8) filled.at<float>(y, x) = big.at<float>(y, x);
    z = filled;
  }
  cv::Mat out;
  z.convertTo(out, CV_16U, 1000.0);
  return out;
}

}  // namespace kp::label
