#include "apps/prediction_overlay.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <string>

#include "apps/keypoint_marks.h"
#include "core/geometry.h"

namespace kp::app {

namespace {

// Draws the marks with image coordinates mapped by q -> q * zoom + shift, so the same drawing
// serves the full picture and the enlarged crop area.
void draw_marks(cv::Mat& img, double zoom, cv::Point2d shift, const PredictRequest& req, const Prediction& p,
                const CadModel* cad, const std::vector<Eigen::Vector2d>& labelled,
                const std::optional<cv::Rect2d>& box) {
  const auto at = [&](double u, double v) { return cv::Point2d(u, v) * zoom + shift; };
  if (cad && p.pose) {
    // Blended, so the glass stays visible under the projected CAD surface.
    cv::Mat dots = img.clone();
    const Eigen::Matrix4d& t = p.pose->object_to_camera;
    for (const auto& s : cad->surface) {
      const Eigen::Vector3d c = t.topLeftCorner<3, 3>() * s + t.topRightCorner<3, 1>();
      if (c.z() <= 0) continue;
      const Eigen::Vector2d uv = project(req.camera, c);
      cv::circle(dots, at(uv.x(), uv.y()), 1, cv::Scalar(255, 200, 0), cv::FILLED, cv::LINE_AA);
    }
    cv::addWeighted(dots, 0.35, img, 0.65, 0, img);
  }
  const cv::Rect2d& r = p.crop_in_image;
  cv::rectangle(img, at(r.x, r.y), at(r.x + r.width, r.y + r.height), cv::Scalar(0, 220, 0), 2, cv::LINE_AA);
  if (box)  // the box the crop was centred on (--box)
    cv::rectangle(img, at(box->x, box->y), at(box->x + box->width, box->y + box->height), cv::Scalar(255, 128, 0), 2,
                  cv::LINE_AA);
  for (const auto& l : labelled) {  // the labels: white crosses
    const cv::Point2d q = at(l.x(), l.y());
    const double a = 4 + zoom;
    cv::line(img, q - cv::Point2d(a, a), q + cv::Point2d(a, a), cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
    cv::line(img, q - cv::Point2d(a, -a), q + cv::Point2d(a, -a), cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
  }
  std::vector<cv::Point2d> points;
  for (const auto& k : p.keypoints) points.push_back(at(k.uvd_image.x(), k.uvd_image.y()));
  draw_numbered_points(img, points, 5 + 2 * zoom);
}

}  // namespace

cv::Mat draw_prediction(const PredictRequest& req, const Prediction& p, const CadModel* cad,
                        const std::vector<Eigen::Vector2d>& labelled, const std::optional<cv::Rect2d>& box) {
  cv::Mat full = req.left.clone();
  draw_marks(full, 1, {0, 0}, req, p, cad, labelled, box);

  // Beside the frame, never over it: the crop's surroundings enlarged to the frame's height (less
  // the lines of text under it), and the numbers of each keypoint.
  const cv::Rect2d& r = p.crop_in_image;
  const cv::Rect src = cv::Rect(cv::Point(int(r.x - 0.2 * r.width), int(r.y - 0.2 * r.height)),
                                cv::Size(int(1.4 * r.width), int(1.4 * r.height))) &
                       cv::Rect(0, 0, full.cols, full.rows);
  std::vector<std::pair<std::string, cv::Scalar>> lines;
  for (std::size_t i = 0; i < p.keypoints.size(); ++i) {
    const auto& k = p.keypoints[i];
    char t[160];
    std::snprintf(t, sizeof t, "%zu: xyz %.3f %.3f %.3f m, d %.1f px", i, k.xyz.x(), k.xyz.y(), k.xyz.z(),
                  k.uvd_image.z());
    lines.emplace_back(t, keypoint_colour(i));
  }
  if (p.pose) {
    char t[120];
    std::snprintf(t, sizeof t, "pose: keypoint fit %.1f mm rms", 1000 * p.pose->rms_m);
    lines.emplace_back(t, cv::Scalar(255, 200, 0));
  }
  if (p.familiarity && p.familiarity->unfamiliar())  // the familiarity check's warning, in red
    lines.emplace_back("unlike the training data: keypoints may be far off", cv::Scalar(60, 60, 255));
  const int line_h = 20, text_h = line_h * static_cast<int>(lines.size() + 1) + 8;
  if (src.area() == 0 || full.rows <= text_h + 40) return full;
  const double zoom = static_cast<double>(full.rows - text_h) / src.height;
  cv::Mat inset;
  cv::resize(req.left(src), inset, cv::Size(), zoom, zoom, zoom >= 1 ? cv::INTER_CUBIC : cv::INTER_AREA);
  draw_marks(inset, zoom, cv::Point2d(-src.x, -src.y) * zoom, req, p, cad, labelled, box);
  int text_w = 0;
  for (const auto& [t, c] : lines)
    text_w = std::max(text_w, cv::getTextSize(t, cv::FONT_HERSHEY_SIMPLEX, 0.5, 1, nullptr).width);
  const int panel_w = std::max(inset.cols, text_w + 12);
  cv::Mat out(full.rows, full.cols + 4 + panel_w, full.type(), cv::Scalar(40, 40, 40));
  full.copyTo(out(cv::Rect(0, 0, full.cols, full.rows)));
  cv::Mat panel = out(cv::Rect(full.cols + 4, 0, panel_w, full.rows));
  inset.copyTo(panel(cv::Rect(0, 0, inset.cols, inset.rows)));
  char title[64];
  std::snprintf(title, sizeof title, "crop area x%.1f", zoom);
  put_text_inside(panel, title, cv::Point2d(6, inset.rows + line_h), cv::Scalar(255, 255, 255));
  for (std::size_t i = 0; i < lines.size(); ++i)
    put_text_inside(panel, lines[i].first, cv::Point2d(6, inset.rows + line_h * (i + 2.0)), lines[i].second);
  return out;
}

}  // namespace kp::app
