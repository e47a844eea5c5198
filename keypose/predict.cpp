#include "keypose/predict.h"

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "keypose/data/batch.h"
#include "keypose/data/model_camera.h"
#include "keypose/loss.h"

namespace kp {

Eigen::Vector2d box_center(double x, double y, double w, double h) {
  KP_REQUIRE(w > 0 && h > 0, "box ", x, ",", y, ",", w, ",", h, ": width and height must be positive");
  return {x + w / 2, y + h / 2};
}

Prediction predict(Context& ctx, KeyPoseModel& model, const tod::ModelCamera& mc, const PredictRequest& req,
                   const CadModel* cad) {
  const auto& cam = req.camera;
  KP_REQUIRE(!req.left.empty() && !req.right.empty(), "predict: missing left or right image");
  KP_REQUIRE(req.left.size() == req.right.size(), "predict: the left image is ", req.left.cols, "x", req.left.rows,
             ", the right ", req.right.cols, "x", req.right.rows);
  KP_REQUIRE(req.left.cols == cam.resx && req.left.rows == cam.resy, "predict: the camera file describes ", cam.resx, "x",
             cam.resy, " images but the images are ", req.left.cols, "x", req.left.rows,
             "; give the data_params.pbtxt of the camera that took them");
  const ModelSpec& spec = model.spec();
  const tod::ResizePlan plan = tod::plan_resize(cam, mc);
  const cv::Mat left = tod::resize_image(req.left, plan), right = tod::resize_image(req.right, plan);
  const tod::CameraModel mcam = tod::resize_camera(cam, plan);
  const tod::CropSpec cs{spec.crop_width, spec.crop_height, spec.crop_offset, 0};
  Prediction p;
  p.crop = tod::crop_window(plan.u(req.center.x()), plan.v(req.center.y()), cs);
  const std::string why = tod::crop_problem(p.crop, left.cols, left.rows, 0);
  KP_REQUIRE(why.empty(), "predict: a crop centred at (", req.center.x(), ", ", req.center.y(),
             ") does not fit in the image: ", why, "; the object must be farther from the image edge");
  cv::Mat lc, rc;
  tod::extract_crops(left, right, p.crop, lc, rc);
  std::vector<float> planes(static_cast<std::size_t>(6 * spec.crop_width * spec.crop_height));
  tod::write_input_planes(lc, rc, planes.data());

  Tape tape;
  tape.set_enabled(false);
  ctx.flush();
  const bool was = ctx.stream().profiling();
  ctx.stream().set_profiling(true);
  const auto out = model.forward(tape, make_var(Tensor::from(ctx, {1, 6, spec.crop_height, spec.crop_width}, planes)), false);
  const std::vector<float> uvd = out.uvd->value.download();
  p.device_ms = ctx.stream().last_device_ms();
  ctx.stream().set_profiling(was);

  for (int k = 0; k < spec.num_kp; ++k) {
    const auto at = static_cast<std::size_t>(k * 3);
    const Eigen::Vector3d crop_px = pixel_uvd({uvd[at], uvd[at + 1], uvd[at + 2]}, spec.crop_width, spec.crop_height);
    KeypointPrediction kp;
    kp.uvd_model = crop_px + Eigen::Vector3d(p.crop.left_x, p.crop.top, 0);
    kp.xyz = mcam.uvd_to_xyz(kp.uvd_model);
    // Back through the resize: u = (u' + 0.5 + crop_x) / s - 0.5; disparity scales with fx.
    kp.uvd_image = {(kp.uvd_model.x() + 0.5 + plan.crop_x) / plan.scale - 0.5,
                    (kp.uvd_model.y() + 0.5 + plan.crop_y) / plan.scale - 0.5, kp.uvd_model.z() / plan.scale};
    p.keypoints.push_back(kp);
  }
  p.crop_in_image = cv::Rect2d((p.crop.left_x + 0.5 + plan.crop_x) / plan.scale - 0.5,
                               (p.crop.top + 0.5 + plan.crop_y) / plan.scale - 0.5, p.crop.width / plan.scale,
                               p.crop.height / plan.scale);
  if (cad) {
    std::vector<Eigen::Vector3d> pts;
    for (const auto& k : p.keypoints) pts.push_back(k.xyz);
    p.pose = fit_pose(*cad, pts);
  }
  return p;
}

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
      cv::circle(dots, at(cam.fx * c.x() / c.z() + cam.cx, cam.fy * c.y() / c.z() + cam.cy), 1,
                 cv::Scalar(255, 200, 0), cv::FILLED, cv::LINE_AA);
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
                                cv::Size(int(1.4 * r.width), int(1.4 * r.height))) & cv::Rect(0, 0, img.cols, img.rows);
  if (zoom < 2 || src.area() == 0) return img;
  cv::Mat inset;
  cv::resize(req.left(src), inset, cv::Size(), zoom, zoom, cv::INTER_CUBIC);
  if ((cv::Rect(0, 0, inset.cols + 4, inset.rows + 4) & cv::Rect(r)).area() > 0) return img;
  draw_marks(inset, zoom, cv::Point2d(-src.x, -src.y) * zoom, req, p, cad, labelled, false);
  cv::rectangle(img, cv::Rect(0, 0, inset.cols + 4, inset.rows + 4), cv::Scalar(255, 255, 255), cv::FILLED);
  inset.copyTo(img(cv::Rect(2, 2, inset.cols, inset.rows)));
  char text[64];
  std::snprintf(text, sizeof text, "crop area x%d", int(zoom));
  cv::putText(img, text, cv::Point(8, inset.rows - 8), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(img, text, cv::Point(8, inset.rows - 8), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return img;
}

}  // namespace kp
