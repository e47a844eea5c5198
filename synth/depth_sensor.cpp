#include "synth/depth_sensor.h"

#include <algorithm>
#include <random>

namespace kp::synth {

cv::Mat sense_depth(const cv::Mat& depth, const DepthSensor& s, std::uint64_t seed) {
  CV_Assert(depth.type() == CV_32FC1);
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
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int yy = std::clamp(y + dy, 0, depth.rows - 1), xx = std::clamp(x + dx, 0, depth.cols - 1);
          const double n = depth.at<float>(yy, xx);
          if (n <= 0) continue;
          near = std::min(near, n);
          far = std::max(far, n);
        }
      double r = z;
      if (far - near > s.edge_jump) {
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
