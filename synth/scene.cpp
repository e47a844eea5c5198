#include "synth/scene.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "synth/texture.h"
#include "tags/tag_family.h"

namespace kp::synth {

cv::Mat Scene::print_board(const Board& b, const std::string& texture, std::uint64_t seed, double mpp,
                           const MatTone& tone) {
  const int w = static_cast<int>(std::lround(b.size.x() / mpp)), h = static_cast<int>(std::lround(b.size.y() / mpp));
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(236, 238, 240));  // white board
  auto to_px = [&](double x, double y) {
    return cv::Point2f(static_cast<float>((x + b.size.x() / 2) / mpp - 0.5),
                       static_cast<float>((b.size.y() / 2 - y) / mpp - 0.5));
  };
  // The texture region.
  const auto& r = b.texture_region;
  const cv::Point2f a = to_px(r[0], r[3]), c = to_px(r[2], r[1]);
  const cv::Rect region(cv::Point(static_cast<int>(std::lround(a.x)), static_cast<int>(std::lround(a.y))),
                        cv::Point(static_cast<int>(std::lround(c.x)), static_cast<int>(std::lround(c.y))));
  make_texture(texture, region.width, region.height, seed, tone).copyTo(img(region));
  // Tags: the family's pattern warped onto its printed square (tag image up = tag +y).
  const TagFamily family(b.family);
  const double printed = b.tag_size * b.printed_scale();
  for (const auto& t : b.tags) {
    const cv::Mat pattern = family.pattern(t.id);
    const int cells = pattern.cols;
    const double ang = t.rotation_deg * M_PI / 180.0, co = std::cos(ang), si = std::sin(ang);
    auto corner = [&](double u, double v) {  // u, v in [-0.5, 0.5] of the printed square, v up
      const double x = printed * (co * u - si * v), y = printed * (si * u + co * v);
      return to_px(t.center.x() + x, t.center.y() + y);
    };
    const cv::Point2f src[3] = {{0, 0}, {static_cast<float>(cells), 0}, {0, static_cast<float>(cells)}};
    const cv::Point2f dst[3] = {corner(-0.5, 0.5), corner(0.5, 0.5), corner(-0.5, -0.5)};
    // Pattern cell edges at integer coordinates: map [0, cells] onto the square's edges.
    cv::Mat m = cv::getAffineTransform(src, dst);
    m.at<double>(0, 2) += 0.5 * (m.at<double>(0, 0) + m.at<double>(0, 1));
    m.at<double>(1, 2) += 0.5 * (m.at<double>(1, 0) + m.at<double>(1, 1));
    cv::Mat ink(img.size(), CV_8UC1), cover = cv::Mat::zeros(img.size(), CV_8UC1);
    cv::warpAffine(pattern, ink, m, img.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(255));
    cv::warpAffine(cv::Mat(pattern.size(), CV_8UC1, cv::Scalar(255)), cover, m, img.size(), cv::INTER_NEAREST);
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; ++x)
        if (cover.at<uchar>(y, x)) {
          const uchar v = ink.at<uchar>(y, x) ? 238 : 22;
          img.at<cv::Vec3b>(y, x) = cv::Vec3b(v, v, v);
        }
  }
  return img;
}

}  // namespace kp::synth
