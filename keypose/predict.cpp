#include "keypose/predict.h"

#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <random>

#include "core/error.h"
#include "keypose/checkpoint.h"
#include "keypose/data/augment.h"
#include "keypose/data/batch.h"
#include "keypose/data/model_camera.h"
#include "keypose/data/sample.h"
#include "keypose/data/targets.h"
#include "keypose/densefusion.h"
#include "keypose/loss.h"

namespace kp {

cv::Rect2d crop_in_image(const tod::CropWindow& crop, const tod::ResizePlan& plan) {
  return {plan.u_image(crop.left_x), plan.v_image(crop.top), crop.width / plan.scale, crop.height / plan.scale};
}

Eigen::Vector2d box_center(double x, double y, double w, double h) {
  KP_REQUIRE(w > 0 && h > 0, "box ", x, ",", y, ",", w, ",", h, ": width and height must be positive");
  return {x + w / 2, y + h / 2};
}

void check_pair_images(const PredictRequest& req) {
  const auto& cam = req.camera;
  KP_REQUIRE(!req.left.empty() && !req.right.empty(), "predict: missing left or right image");
  KP_REQUIRE(req.left.type() == CV_8UC3 && req.right.type() == CV_8UC3,
             "predict: the images must be 8-bit colour (BGR, 3 channels)");
  KP_REQUIRE(req.left.size() == req.right.size(), "predict: the left image is ", req.left.cols, "x", req.left.rows,
             ", the right ", req.right.cols, "x", req.right.rows);
  KP_REQUIRE(req.left.cols == cam.resx && req.left.rows == cam.resy, "predict: the camera file describes ", cam.resx,
             "x", cam.resy, " images but the images are ", req.left.cols, "x", req.left.rows,
             "; give the data_params.pbtxt of the camera that took them");
}

namespace {

// One request taken to the model camera and cropped: what the network sees and what maps its
// output back to the original image.
struct PreparedCrop {
  tod::ResizePlan plan;
  tod::CameraModel model_camera;
  tod::CropWindow crop;
  tod::CropPoints points;  // a network that reads depth: the depth's points in the crop
};

// The request's depth points in its crop, for a network that reads depth: drawn with a fixed seed,
// so that a request always gives the same prediction.
tod::CropPoints depth_points(const ModelSpec& spec, const PredictRequest& req, const PreparedCrop& c) {
  KP_REQUIRE(!req.depth.empty(),
             "predict: this model reads depth (network: densefusion); give the depth image "
             "registered with the left image (keypose predict --depth FILE)");
  KP_REQUIRE(req.depth.type() == CV_32FC1 && req.depth.size() == req.left.size(),
             "predict: the depth image must be "
             "one channel of float metres the size of the left image (",
             req.left.cols, "x", req.left.rows, ")");
  const cv::Mat depth = tod::resize_image(req.depth, c.plan, true);
  std::mt19937_64 rng(tod::kEvalPointSeed);  // as evaluation draws them
  tod::CropPoints p = tod::crop_depth_points(depth, c.model_camera, Eigen::Matrix4d::Identity(), c.model_camera, c.crop,
                                             {}, spec.num_points, rng);
  KP_REQUIRE(!p.points.empty(), "predict: the depth image has no depth in the crop around (", req.center.x(), ", ",
             req.center.y(), ")");
  return p;
}

// What the RGB-D baseline takes beside the images: the crops' points and their geometry.
PointInputs upload_crop_points(Context& ctx, const ModelSpec& spec, const std::vector<PreparedCrop>& crops) {
  tod::HostBatch b;
  b.size = static_cast<int>(crops.size());
  b.num_kp = spec.num_kp;
  b.width = spec.crop_width;
  b.height = spec.crop_height;
  b.num_points = spec.num_points;
  for (const PreparedCrop& c : crops) {
    tod::append_points(b, c.points.points, c.points.pixels);
    const Eigen::Matrix4d q = tod::crop_to_camera(c.model_camera, c.crop);
    for (int i = 0; i < 16; ++i) b.crop_to_camera.push_back(static_cast<float>(q(i / 4, i % 4)));
  }
  return upload_points(ctx, b);
}

PreparedCrop prepare(const tod::ModelCamera& mc, const ModelSpec& spec, const PredictRequest& req, float* planes) {
  const auto& cam = req.camera;
  check_pair_images(req);
  PreparedCrop c{tod::plan_resize(cam, mc), {}, {}};
  const cv::Mat left = tod::resize_image(req.left, c.plan), right = tod::resize_image(req.right, c.plan);
  c.model_camera = tod::resize_camera(cam, c.plan);
  const tod::CropSpec cs{spec.crop_width, spec.crop_height, spec.crop_offset, 0};
  c.crop = tod::crop_window(c.plan.u(req.center.x()), c.plan.v(req.center.y()), cs);
  if (!tod::crop_problem(c.crop, left.cols, left.rows, 0).empty()) {
    // Said in the user's image pixels: the centres whose crops fit (both crops inside the model
    // image, the right one `offset` px further left), mapped back from the model camera.
    const tod::CentreRange r = tod::crop_centre_range(cs, left.cols, left.rows, 0);
    char range[240];
    std::snprintf(range, sizeof range, "u from %.0f to %.0f and v from %.0f to %.0f", c.plan.u_image(r.u_min),
                  c.plan.u_image(r.u_max), c.plan.v_image(r.v_min), c.plan.v_image(r.v_max));
    throw Error(detail::concat("predict: the crop centre (", req.center.x(), ", ", req.center.y(),
                               ") lies outside the ", cam.resx, "x", cam.resy,
                               " image's range where this model's crops fit: ", range, " (image px; the model's ",
                               spec.crop_width, "x", spec.crop_height, " crop and the right one ", spec.crop_offset,
                               " px further left must lie inside the image); the object must be farther from the "
                               "image edge"));
  }
  cv::Mat lc, rc;
  tod::extract_crops(left, right, c.crop, lc, rc);
  tod::write_input_planes(lc, rc, planes);
  if (spec.densefusion) c.points = depth_points(spec, req, c);
  return c;
}

// The object's 6D pose from the predicted keypoints, given its CAD keypoints.
void add_pose(Prediction& p, const CadModel* cad) {
  if (!cad) return;
  std::vector<Eigen::Vector3d> pts;
  for (const auto& k : p.keypoints) pts.push_back(k.xyz);
  p.pose = fit_pose(*cad, pts);
}

// Root mean square distance of a probability map (h x w, summing to 1) from its expectation.
double map_spread(const float* p, int w, int h, double u, double v) {
  double s = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) s += p[y * w + x] * ((x - u) * (x - u) + (y - v) * (y - v));
  return std::sqrt(std::max(s, 0.0));
}

// One forward pass over the requests; with `measures`, each request's trunk layer means too.
std::vector<Prediction> predict_pass(Context& ctx, KeypointNetwork& model, const tod::ModelCamera& mc,
                                     std::span<const PredictRequest> requests, const CadModel* cad,
                                     NetworkTensors* tensors, std::vector<FamiliarityMeasure>* measures) {
  KP_REQUIRE(!requests.empty(), "predict: no crops given");
  const ModelSpec& spec = model.spec();
  const std::int64_t n = static_cast<std::int64_t>(requests.size()), w = spec.crop_width, h = spec.crop_height;
  const std::size_t sample = static_cast<std::size_t>(6 * w * h);
  std::vector<float> planes(static_cast<std::size_t>(n) * sample);
  std::vector<PreparedCrop> crops;
  for (std::size_t i = 0; i < requests.size(); ++i)
    crops.push_back(prepare(mc, spec, requests[i], planes.data() + i * sample));

  Tape tape;
  tape.set_enabled(false);
  ctx.flush();
  const bool was = ctx.stream().profiling();
  ctx.stream().set_profiling(true);
  const Var images = make_var(Tensor::from(ctx, {n, 6, h, w}, planes));
  const std::optional<PointInputs> points =
      spec.densefusion ? std::optional(upload_crop_points(ctx, spec, crops)) : std::nullopt;
  const NetworkOutput out =
      measures
          ? keypose_network(model, "the familiarity check and test-time mirroring").forward(tape, images, false, true)
          : model.forward(tape, network_input(images, points), false);
  // Everything the pass gives in one submit (uvd, prob, the layer means): one copy out each where
  // device memory is not mapped.
  std::vector<Tensor> results{out.uvd->value};
  if (out.prob) results.push_back(out.prob->value);
  for (const Var& layer : out.layer_means) results.push_back(layer->value);
  std::vector<std::vector<float>> got = Tensor::download_all(results);
  const double device_ms = ctx.stream().last_device_ms();
  ctx.stream().set_profiling(was);
  const std::vector<float> uvd = std::move(got[0]);
  const std::vector<float> prob = out.prob ? std::move(got[1]) : std::vector<float>();
  if (measures) {
    measures->assign(requests.size(), {});
    for (std::size_t l = out.prob ? 2 : 1; l < got.size(); ++l) {
      const std::vector<float>& m = got[l];  // [n, C]
      const std::size_t c = m.size() / requests.size();
      for (std::size_t i = 0; i < requests.size(); ++i)
        (*measures)[i].layer_means.emplace_back(m.begin() + static_cast<std::ptrdiff_t>(i * c),
                                                m.begin() + static_cast<std::ptrdiff_t>((i + 1) * c));
    }
  }
  if (tensors) {
    tensors->samples += n;
    tensors->input.insert(tensors->input.end(), planes.begin(), planes.end());
    tensors->uvd.insert(tensors->uvd.end(), uvd.begin(), uvd.end());
  }

  std::vector<Prediction> all;
  for (std::size_t i = 0; i < requests.size(); ++i) {
    const PreparedCrop& c = crops[i];
    const tod::ResizePlan& plan = c.plan;
    Prediction p;
    p.crop = c.crop;
    p.device_ms = device_ms;
    for (int k = 0; k < spec.num_kp; ++k) {
      const auto at = (i * static_cast<std::size_t>(spec.num_kp) + static_cast<std::size_t>(k)) * 3;
      const Eigen::Vector3d crop_px = pixel_uvd({uvd[at], uvd[at + 1], uvd[at + 2]}, spec.crop_width, spec.crop_height);
      KeypointPrediction kp;
      kp.uvd_model = crop_px + Eigen::Vector3d(p.crop.left_x, p.crop.top, 0);
      kp.xyz = c.model_camera.uvd_to_xyz(kp.uvd_model);
      // Back through the resize; disparity scales with fx.
      kp.uvd_image = {plan.u_image(kp.uvd_model.x()), plan.v_image(kp.uvd_model.y()), kp.uvd_model.z() / plan.scale};
      if (!prob.empty())
        kp.spread_px = map_spread(prob.data() + (at / 3) * static_cast<std::size_t>(w * h), spec.crop_width,
                                  spec.crop_height, crop_px.x(), crop_px.y()) /
                       plan.scale;
      p.keypoints.push_back(kp);
    }
    p.crop_in_image = crop_in_image(p.crop, plan);
    add_pose(p, cad);
    all.push_back(std::move(p));
  }
  return all;
}

}  // namespace

bool crop_fits(const tod::ModelCamera& mc, const ModelSpec& spec, const PredictRequest& req) {
  const tod::ResizePlan plan = tod::plan_resize(req.camera, mc);
  const tod::CropWindow crop = tod::crop_window(plan.u(req.center.x()), plan.v(req.center.y()),
                                                {spec.crop_width, spec.crop_height, spec.crop_offset, 0});
  return tod::crop_problem(crop, plan.width, plan.height, 0).empty();
}

std::vector<Prediction> predict_batch(Context& ctx, KeypointNetwork& model, const tod::ModelCamera& mc,
                                      std::span<const PredictRequest> requests, const CadModel* cad,
                                      NetworkTensors* tensors) {
  return predict_pass(ctx, model, mc, requests, cad, tensors, nullptr);
}

TwoWayPredictions predict_two_ways(Context& ctx, KeypointNetwork& model, const tod::ModelCamera& mc,
                                   std::span<const PredictRequest> requests, const std::vector<int>& sym,
                                   const CadModel* cad) {
  TwoWayPredictions r;
  r.plain = predict_pass(ctx, model, mc, requests, cad, nullptr, &r.measures);
  r.mirrored.resize(requests.size());
  std::vector<PredictRequest> mirrored;
  std::vector<std::size_t> of;  // the request each mirrored one belongs to
  for (std::size_t i = 0; i < requests.size(); ++i) {
    const PredictRequest& q = requests[i];
    PredictRequest m;
    cv::flip(q.right, m.left, 1);
    cv::flip(q.left, m.right, 1);
    m.camera = q.camera;
    m.camera.cx = q.camera.resx - 1 - q.camera.cx;
    // The centre's point in the right image, at the object's predicted disparity, mirrored.
    double d = 0;
    for (const auto& k : r.plain[i].keypoints) d += k.uvd_image.z() / static_cast<double>(r.plain[i].keypoints.size());
    m.center = tod::mirror_uvd({q.center.x(), q.center.y(), d}, q.camera.resx).head<2>();
    if (!crop_fits(mc, model.spec(), m)) continue;  // kept on one crop, as eval's edge rule does
    mirrored.push_back(std::move(m));
    of.push_back(i);
  }
  if (mirrored.empty()) return r;
  const std::vector<Prediction> flipped = predict_pass(ctx, model, mc, mirrored, nullptr, nullptr, nullptr);
  const auto perms = tod::symmetric_permutations(model.spec().num_kp, sym);
  for (std::size_t j = 0; j < flipped.size(); ++j) {
    const std::size_t i = of[j];
    const Prediction& p = r.plain[i];
    std::vector<KeypointPrediction> back = flipped[j].keypoints;
    std::vector<Eigen::Vector3d> here, there;
    for (auto& k : back) {
      k.uvd_image = tod::mirror_uvd(k.uvd_image, requests[i].camera.resx);
      there.push_back(k.uvd_image);
    }
    for (const auto& k : p.keypoints) here.push_back(k.uvd_image);
    const std::vector<int>& order = tod::closest_permutation(perms, there, here);
    const double scale = tod::plan_resize(requests[i].camera, mc).scale;  // image px -> model px
    double worst = 0;
    for (std::size_t k = 0; k < p.keypoints.size(); ++k) {
      r.mirrored[i].push_back(back[static_cast<std::size_t>(order[k])]);
      worst = std::max(worst, std::abs(here[k].z() - r.mirrored[i].back().uvd_image.z()) * scale);
    }
    r.measures[i].mirror_px = worst;
    r.plain[i].device_ms += flipped[j].device_ms;
  }
  return r;
}

std::vector<Prediction> predict_batch_checked(Context& ctx, KeypointNetwork& model, const tod::ModelCamera& mc,
                                              std::span<const PredictRequest> requests, const std::vector<int>& sym,
                                              const CadModel* cad, const FamiliarityModel* familiarity,
                                              bool mirror_average) {
  if (!familiarity && !mirror_average) return predict_batch(ctx, model, mc, requests, cad);
  TwoWayPredictions two = predict_two_ways(ctx, model, mc, requests, sym, cad);
  for (std::size_t i = 0; i < requests.size(); ++i) {
    Prediction& p = two.plain[i];
    if (familiarity) p.familiarity = familiarity->score(two.measures[i]);
    if (!mirror_average || two.mirrored[i].empty()) continue;
    const tod::ResizePlan plan = tod::plan_resize(requests[i].camera, mc);
    const tod::CameraModel camera = tod::resize_camera(requests[i].camera, plan);
    for (std::size_t k = 0; k < p.keypoints.size(); ++k) {
      KeypointPrediction& kp = p.keypoints[k];
      const KeypointPrediction& q = two.mirrored[i][k];
      kp.uvd_image = 0.5 * (kp.uvd_image + q.uvd_image);
      kp.uvd_model = {plan.u(kp.uvd_image.x()), plan.v(kp.uvd_image.y()), kp.uvd_image.z() * plan.scale};
      kp.xyz = camera.uvd_to_xyz(kp.uvd_model);
      if (kp.spread_px && q.spread_px) kp.spread_px = 0.5 * (*kp.spread_px + *q.spread_px);
    }
    p.mirror_averaged = true;
    add_pose(p, cad);
  }
  return std::move(two.plain);
}

Prediction predict(Context& ctx, KeypointNetwork& model, const tod::ModelCamera& mc, const PredictRequest& req,
                   const CadModel* cad) {
  return std::move(predict_batch(ctx, model, mc, std::span<const PredictRequest>(&req, 1), cad).front());
}

}  // namespace kp
