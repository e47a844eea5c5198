#include "apps/keypoint_marks.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace kp::app {

namespace {
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kTextScale = 0.5;
}  // namespace

cv::Scalar keypoint_colour(std::size_t i) {
  const cv::Scalar colours[] = {{0, 0, 255}, {0, 255, 255}, {255, 0, 255}, {0, 128, 255}};
  return colours[i % 4];
}

void put_text_inside(cv::Mat& img, const std::string& text, cv::Point2d at, const cv::Scalar& colour) {
  int base = 0;
  const cv::Size size = cv::getTextSize(text, kFont, kTextScale, 1, &base);
  const cv::Point p(
      static_cast<int>(std::clamp(at.x, 2.0, std::max(2.0, img.cols - size.width - 2.0))),
      static_cast<int>(std::clamp(at.y, size.height + 2.0, std::max(size.height + 2.0, img.rows - base - 2.0))));
  cv::putText(img, text, p, kFont, kTextScale, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(img, text, p, kFont, kTextScale, colour, 1, cv::LINE_AA);
}

void draw_numbered_points(cv::Mat& img, const std::vector<cv::Point2d>& points, double radius) {
  cv::Point2d centre(0, 0);
  for (const auto& q : points) centre += q;
  if (!points.empty()) centre /= static_cast<double>(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const cv::Point2d q = points[i];
    cv::circle(img, q, radius, keypoint_colour(i), 2, cv::LINE_AA);
    cv::Point2d away = q - centre;
    const double n = std::hypot(away.x, away.y);
    away = n > 1e-6 ? away / n : cv::Point2d(0.7, -0.7);
    // The number's box (about 9 x 10 px) centred on a point beyond the circle.
    put_text_inside(img, std::to_string(i), q + away * (radius + 9) + cv::Point2d(-4, 5), keypoint_colour(i));
  }
}

}  // namespace kp::app
