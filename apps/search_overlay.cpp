#include "apps/search_overlay.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "apps/keypoint_marks.h"
#include "keypose/data/crop.h"

namespace kp::app {

namespace {

// The crop a centre in the model image gives, in the original image's pixels.
cv::Rect2d crop_at(const Eigen::Vector2d& center_model, const ModelSpec& spec, const tod::ResizePlan& plan) {
  return crop_in_image(
      tod::crop_window(center_model.x(), center_model.y(), {spec.crop_width, spec.crop_height, spec.crop_offset, 0}),
      plan);
}

}  // namespace

cv::Mat draw_search(const PredictRequest& pair, const PairSearch& s, const ModelSpec& spec, double min_score) {
  cv::Mat out = pair.left.clone();
  if (!s.heat.empty()) {
    // The model image's heat back to the original pixels: u' = (u + 0.5) s - 0.5 - crop_x.
    const tod::ResizePlan& p = s.plan;
    const cv::Matx23d to_model(p.scale, 0, 0.5 * p.scale - 0.5 - p.crop_x, 0, p.scale, 0.5 * p.scale - 0.5 - p.crop_y);
    cv::Mat heat, level, colour;
    cv::warpAffine(s.heat, heat, to_model, out.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, 0);
    // The map's own scale (1 at a trained object's centre, 0 away from objects), clamped.
    heat.convertTo(level, CV_8U, 255.0);
    cv::applyColorMap(level, colour, cv::COLORMAP_INFERNO);
    // Faint: at most half the colour map where the map is 1, none where it is 0.
    for (int y = 0; y < out.rows; ++y)
      for (int x = 0; x < out.cols; ++x) {
        const double a = 0.5 * level.at<uchar>(y, x) / 255.0;
        cv::Vec3b& o = out.at<cv::Vec3b>(y, x);
        const cv::Vec3b& c = colour.at<cv::Vec3b>(y, x);
        for (int ch = 0; ch < 3; ++ch) o[ch] = cv::saturate_cast<uchar>((1 - a) * o[ch] + a * c[ch]);
      }
  }
  char text[160];
  if (s.found.empty()) {
    const cv::Rect2d r = crop_at(s.best.center_model, spec, s.plan);
    cv::rectangle(out, r, cv::Scalar(60, 60, 255), 2, cv::LINE_AA);
    std::snprintf(text, sizeof text, "not found: best score %.2f < %.2f", s.best.score, min_score);
    put_text_inside(out, text, cv::Point2d(r.x, r.y - 6), cv::Scalar(60, 60, 255));
  }
  for (std::size_t i = 0; i < s.found.size(); ++i) {
    const cv::Rect2d r = crop_at(s.found[i].center_model, spec, s.plan);
    cv::rectangle(out, r, cv::Scalar(0, 220, 0), 2, cv::LINE_AA);
    std::snprintf(text, sizeof text, "found, score %.2f", s.found[i].score);
    put_text_inside(out, text, cv::Point2d(r.x, r.y - 6), cv::Scalar(0, 220, 0));
  }
  return out;
}

}  // namespace kp::app
