#include "keypose/data/model_camera.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace kp::tod {

ResizePlan plan_resize(const CameraModel& camera, const ModelCamera& model) {
  KP_REQUIRE(camera.fx > 0 && camera.resx > 0 && camera.resy > 0, "model camera: source camera fx ", camera.fx,
             " and resolution ", camera.resx, "x", camera.resy, " must be positive");
  KP_REQUIRE(model.fx > 0 && model.width > 0 && model.height > 0, "model camera: fx ", model.fx, " and size ",
             model.width, "x", model.height, " must be positive");
  ResizePlan p;
  p.scale = model.fx / camera.fx;
  p.scaled_width = static_cast<int>(std::lround(camera.resx * p.scale));
  p.scaled_height = static_cast<int>(std::lround(camera.resy * p.scale));
  p.width = model.width;
  p.height = model.height;
  const double extra_x = camera.resx * p.scale - model.width, extra_y = camera.resy * p.scale - model.height;
  KP_REQUIRE(extra_x > -1.5 && extra_y > -1.5, "model camera: a ", camera.resx, "x", camera.resy, " image at fx ",
             camera.fx, " is ", camera.resx * p.scale, "x", camera.resy * p.scale, " at fx ", model.fx,
             ", smaller than the model image ", model.width, "x", model.height, "; choose a smaller model image or fx");
  if (extra_x > 1.5) p.crop_x = (p.scaled_width - model.width) / 2;
  if (extra_y > 1.5) p.crop_y = (p.scaled_height - model.height) / 2;
  return p;
}

cv::Mat resize_image(const cv::Mat& image, const ResizePlan& plan, bool nearest) {
  // The scale factors, not a target size: OpenCV then maps with exactly s on both axes (a
  // rounded target size would give each axis its own slightly different scale).
  cv::Mat scaled;
  cv::resize(image, scaled, cv::Size(), plan.scale, plan.scale,
             nearest          ? cv::INTER_NEAREST_EXACT
             : plan.scale < 1 ? cv::INTER_AREA
                              : cv::INTER_LINEAR);
  KP_REQUIRE(scaled.cols == plan.scaled_width && scaled.rows == plan.scaled_height, "model camera: resize gave ",
             scaled.cols, "x", scaled.rows, ", planned ", plan.scaled_width, "x", plan.scaled_height);
  // Cut the border; where the scaled image is a pixel short, repeat its edge.
  cv::Mat out(plan.height, plan.width, image.type());
  const int w = std::min(plan.width, scaled.cols - plan.crop_x), h = std::min(plan.height, scaled.rows - plan.crop_y);
  scaled(cv::Rect(plan.crop_x, plan.crop_y, w, h)).copyTo(out(cv::Rect(0, 0, w, h)));
  if (w < plan.width || h < plan.height)
    cv::copyMakeBorder(out(cv::Rect(0, 0, w, h)).clone(), out, 0, plan.height - h, 0, plan.width - w,
                       cv::BORDER_REPLICATE);
  return out;
}

CameraModel resize_camera(const CameraModel& c, const ResizePlan& p) {
  CameraModel r = c;
  r.fx = c.fx * p.scale;
  r.fy = c.fy * p.scale;
  r.cx = p.u(c.cx);
  r.cy = p.v(c.cy);
  r.resx = p.width;
  r.resy = p.height;
  return r;
}

View resize_view(const View& view, const ModelCamera& model) {
  const ResizePlan plan = plan_resize(view.camera, model);
  View r = view;
  r.camera = resize_camera(view.camera, plan);
  for (auto& k : r.keypoints) {
    k.u = plan.u(k.u);
    k.v = plan.v(k.v);
  }
  return r;
}

FrameLabels resize_labels(const FrameLabels& labels, const ModelCamera& model) {
  FrameLabels r;
  r.kp_target = resize_view(labels.kp_target, model);
  for (const auto& v : labels.proj_targets) r.proj_targets.push_back(resize_view(v, model));
  r.mirrored = labels.mirrored;
  return r;
}

}  // namespace kp::tod
