#include "apps/prediction_overlay.h"

#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "core/geometry.h"

namespace kp::app {

namespace {

// Draws the marks with image coordinates mapped by q -> q * zoom + shift, so the same drawing
// serves the full picture and the enlarged inset of the crop.
void draw_marks(cv::Mat& img, double zoom, cv::Point2d shift, const PredictRequest& req, const Prediction& p,
                const CadModel* cad, const std::vector<Eigen::Vector2d>& labelled, bool with_text) {
  const auto at = [&](double u, double v) { return cv::Point2d(u, v) * zoom + shift; };
  if (cad && p.pose) {
    // Blended, so the glass stays visible under the projected CAD surface.
    cv::Mat dots = img.clone();
    const Eigen::Matrix4d& t = p.pose->object_to_camera;
    const auto& cam = req.camera;
    for (const auto& s : cad->surface) {
      const Eigen::Vector3d c = t.topLeftCorner<3, 3>() * s + t.topRightCorner<3, 1>();
      if (c.z() <= 0) continue;
      const Eigen::Vector2d uv = project(cam, c);
      cv::circle(dots, at(uv.x(), uv.y()), 1, cv::Scalar(255, 200, 0), cv::FILLED, cv::LINE_AA);
    }
    cv::addWeighted(dots, 0.35, img, 0.65, 0, img);
  }
  const cv::Rect2d& r = p.crop_in_image;
  cv::rectangle(img, at(r.x, r.y), at(r.x + r.width, r.y + r.height), cv::Scalar(0, 220, 0), 2, cv::LINE_AA);
  for (const auto& l : labelled) {  // the labels: white crosses
    const cv::Point2d q = at(l.x(), l.y());
    const double a = 4 + zoom;
    cv::line(img, q - cv::Point2d(a, a), q + cv::Point2d(a, a), cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
    cv::line(img, q - cv::Point2d(a, -a), q + cv::Point2d(a, -a), cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
  }
  const cv::Scalar colours[] = {{0, 0, 255}, {0, 255, 255}, {255, 0, 255}, {0, 128, 255}};
  for (std::size_t i = 0; i < p.keypoints.size(); ++i) {
    const auto& k = p.keypoints[i];
    const cv::Point2d q = at(k.uvd_image.x(), k.uvd_image.y());
    const cv::Scalar c = colours[i % 4];
    cv::circle(img, q, 5 + 2 * zoom, c, 2, cv::LINE_AA);
    char text[96];
    if (with_text)
      std::snprintf(text, sizeof text, "%zu: %.3f %.3f %.3f m", i, k.xyz.x(), k.xyz.y(), k.xyz.z());
    else
      std::snprintf(text, sizeof text, "%zu", i);
    const cv::Point2d o = q + cv::Point2d(8 + 2 * zoom, -8);
    cv::putText(img, text, o, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(img, text, o, cv::FONT_HERSHEY_SIMPLEX, 0.55, c, 1, cv::LINE_AA);
  }
}

}  // namespace

cv::Mat draw_prediction(const PredictRequest& req, const Prediction& p, const CadModel* cad,
                        const std::vector<Eigen::Vector2d>& labelled) {
  cv::Mat img = req.left.clone();
  draw_marks(img, 1, {0, 0}, req, p, cad, labelled, true);
  // The object is small in a full frame: an enlarged copy of the crop's surroundings goes in the
  // top-left corner (when the frame is large enough to hold it without covering the crop).
  const cv::Rect2d& r = p.crop_in_image;
  const double zoom = std::floor(std::min(0.45 * img.cols / (1.4 * r.width), 0.6 * img.rows / (1.4 * r.height)));
  const cv::Rect src = cv::Rect(cv::Point(int(r.x - 0.2 * r.width), int(r.y - 0.2 * r.height)),
                                cv::Size(int(1.4 * r.width), int(1.4 * r.height))) &
                       cv::Rect(0, 0, img.cols, img.rows);
  if (zoom < 2 || src.area() == 0) return img;
  cv::Mat inset;
  cv::resize(req.left(src), inset, cv::Size(), zoom, zoom, cv::INTER_CUBIC);
  if ((cv::Rect(0, 0, inset.cols + 4, inset.rows + 4) & cv::Rect(r)).area() > 0) return img;
  draw_marks(inset, zoom, cv::Point2d(-src.x, -src.y) * zoom, req, p, cad, labelled, false);
  cv::rectangle(img, cv::Rect(0, 0, inset.cols + 4, inset.rows + 4), cv::Scalar(255, 255, 255), cv::FILLED);
  inset.copyTo(img(cv::Rect(2, 2, inset.cols, inset.rows)));
  char text[64];
  std::snprintf(text, sizeof text, "crop area x%d", int(zoom));
  cv::putText(img, text, cv::Point(8, inset.rows - 8), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 3,
              cv::LINE_AA);
  cv::putText(img, text, cv::Point(8, inset.rows - 8), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(255, 255, 255), 1,
              cv::LINE_AA);
  return img;
}

}  // namespace kp::app
