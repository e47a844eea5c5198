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
  KP_REQUIRE(req.left.cols == cam.resx && req.left.rows == cam.resy, "predict: the camera file describes ", cam.resx,
             "x", cam.resy, " images but the images are ", req.left.cols, "x", req.left.rows,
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
  const auto out =
      model.forward(tape, make_var(Tensor::from(ctx, {1, 6, spec.crop_height, spec.crop_width}, planes)), false);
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

}  // namespace kp
