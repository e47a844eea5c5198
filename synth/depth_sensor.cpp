#include "synth/depth_sensor.h"

#include <algorithm>
#include <random>

namespace kp::synth {

namespace {

// The nearest and farthest depth over the 3x3 neighbourhood of (x, y) (clamped at the borders;
// 0 = nothing there, skipped), widening [near, far].
void span(const cv::Mat& depth, int x, int y, double& near, double& far) {
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const int yy = std::clamp(y + dy, 0, depth.rows - 1), xx = std::clamp(x + dx, 0, depth.cols - 1);
      const double n = depth.at<float>(yy, xx);
      if (n <= 0) continue;
      near = std::min(near, n);
      far = std::max(far, n);
    }
}

}  // namespace

cv::Mat sense_depth(const cv::Mat& depth, const DepthSensor& s, std::uint64_t seed, const cv::Mat& surfaces) {
  CV_Assert(depth.type() == CV_32FC1);
  CV_Assert(surfaces.empty() || (surfaces.type() == CV_32FC1 && surfaces.size() == depth.size()));
  cv::Mat out = cv::Mat::zeros(depth.size(), CV_32F);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  std::normal_distribution<double> normal(0, 1);
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      const double z = depth.at<float>(y, x);
      // Drawn for every pixel in the same order, so one pixel's fate does not shift the others'.
      const double u_hole = unit(rng), u_mix = unit(rng), u_drop = unit(rng), e = normal(rng);
      if (z <= 0) continue;
      double near = z, far = z;
      span(depth, x, y, near, far);
      bool edge = far - near > s.edge_jump;
      if (!surfaces.empty()) {  // a surface read through: its silhouette's edge, between it and beside it
        double s_near = 1e9, s_far = 0;
        span(surfaces, x, y, s_near, s_far);
        if (s_far - s_near > s.edge_jump) {
          edge = true;
          near = std::min(near, s_near);
          far = std::max(far, s_far);
        }
      }
      double r = z;
      if (edge) {
        if (u_hole < s.edge_hole) continue;
        r = near + u_mix * (far - near);
      }
      if (u_drop < s.dropout) continue;
      r += e * (s.noise_floor + s.noise_quadratic * r * r);
      if (r < s.min_range || r > s.max_range) continue;
      out.at<float>(y, x) = static_cast<float>(r);
    }
  return out;
}

}  // namespace kp::synth
