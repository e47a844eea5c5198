// keypose predict: keypoints (UVD in the image, camera-frame XYZ) of the object in a stereo pair,
// around a given centre or box; with a CAD keypoint file also its 6D pose, drawn on an overlay.
// With --data, every frame of TOD folders, cropped at its labelled centroid.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "apps/commands.h"
#include "apps/json_file.h"
#include "apps/prediction_overlay.h"
#include "apps/progress.h"
#include "keypose/checkpoint.h"
#include "keypose/data/image_io.h"
#include "keypose/predict.h"

namespace kp::app {

namespace {

nlohmann::json prediction_json(const Prediction& p) {
  nlohmann::json kps = nlohmann::json::array();
  for (const auto& k : p.keypoints)
    kps.push_back({{"uvd", {k.uvd_image.x(), k.uvd_image.y(), k.uvd_image.z()}},
                   {"xyz", {k.xyz.x(), k.xyz.y(), k.xyz.z()}},
                   {"uvd_model_camera", {k.uvd_model.x(), k.uvd_model.y(), k.uvd_model.z()}}});
  nlohmann::json j{{"keypoints", kps},
                   {"crop", {p.crop_in_image.x, p.crop_in_image.y, p.crop_in_image.width, p.crop_in_image.height}},
                   {"device_ms", p.device_ms}};
  if (p.pose) {
    std::vector<double> m;
    for (int i = 0; i < 16; ++i) m.push_back(p.pose->object_to_camera(i / 4, i % 4));
    j["pose"] = {{"object_to_camera", m}, {"rms_m", p.pose->rms_m}, {"determined", p.pose->determined}};
  }
  return j;
}

void print_prediction(const Prediction& p) {
  for (std::size_t i = 0; i < p.keypoints.size(); ++i) {
    const auto& k = p.keypoints[i];
    std::printf("  kp %zu  uvd (%8.2f %8.2f %7.2f) px   xyz (%7.4f %7.4f %7.4f) m\n", i, k.uvd_image.x(),
                k.uvd_image.y(), k.uvd_image.z(), k.xyz.x(), k.xyz.y(), k.xyz.z());
  }
  if (p.pose) {
    const auto& t = p.pose->object_to_camera;
    std::printf("  pose: translation (%.4f %.4f %.4f) m, keypoint fit rms %.1f mm%s\n", t(0, 3), t(1, 3), t(2, 3),
                1000 * p.pose->rms_m,
                p.pose->determined ? "" : " (fewer than 3 non-collinear keypoints: rotation about their axis unknown)");
  }
  std::printf("  device time %.2f ms\n", p.device_ms);
}

}  // namespace

void add_predict_command(CLI::App& app, const GlobalOptions& global) {
  struct Options {
    std::string model, left, right, camera, cad, out, overlay;
    std::vector<double> center, box;
    std::vector<std::string> data;
    int frames = 0;
    bool quiet = false;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = app.add_subcommand("predict", "Keypoints (and the 6D pose) of an object in a stereo pair");
  cmd->add_option("--model", o->model, "Model folder from keypose train")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--left", o->left, "Left image")->check(CLI::ExistingFile);
  cmd->add_option("--right", o->right, "Right image")->check(CLI::ExistingFile);
  cmd->add_option("--camera", o->camera, "data_params.pbtxt of the camera")->check(CLI::ExistingFile);
  auto* center =
      cmd->add_option("--center", o->center, "Object centre U,V in the left image (px)")->delimiter(',')->expected(2);
  auto* box =
      cmd->add_option("--box", o->box, "Object box X,Y,W,H in the left image (px)")->delimiter(',')->expected(4);
  center->excludes(box);
  cmd->add_option("--data", o->data, "Batch mode: every frame of these TOD folders")->check(CLI::ExistingDirectory);
  cmd->add_option("--cad", o->cad, "CAD keypoint file (.obj): adds the 6D pose")->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out, "Write the predictions as JSON");
  cmd->add_option("--overlay", o->overlay, "Overlay PNG (batch mode: a folder of them)");
  cmd->add_option("--frames", o->frames, "Batch mode: only this many frames, spread evenly (default: all)")
      ->check(CLI::Range(1, 1000000));
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->callback([o, &global] {
    Context ctx({global.device});
    LoadedModel m = load_model(ctx, o->model);
    std::optional<CadModel> cad;
    if (!o->cad.empty()) cad = read_cad(o->cad);
    KP_REQUIRE(!cad || static_cast<int>(cad->keypoints.size()) == m.info.spec.num_kp, o->cad, " has ",
               cad ? cad->keypoints.size() : 0, " keypoints, the model predicts ", m.info.spec.num_kp);
    nlohmann::json all;
    if (!o->data.empty()) {
      const tod::Dataset d = tod::read_dataset({o->data.begin(), o->data.end()});
      if (!o->overlay.empty()) std::filesystem::create_directories(o->overlay);
      // Every frame, or --frames of them spread evenly over the folders.
      std::vector<std::pair<const tod::Sequence*, const tod::Frame*>> chosen;
      for (const auto& s : d.sequences)
        for (const auto& f : s.frames) chosen.emplace_back(&s, &f);
      KP_REQUIRE(!chosen.empty(), "predict: no frames in the --data folders");
      if (o->frames > 0 && static_cast<std::size_t>(o->frames) < chosen.size()) {
        std::vector<std::pair<const tod::Sequence*, const tod::Frame*>> picked;
        for (int i = 0; i < o->frames; ++i)
          picked.push_back(chosen[i * chosen.size() / static_cast<std::size_t>(o->frames)]);
        chosen = std::move(picked);
      }
      Progress progress("predict", o->quiet);
      std::size_t done = 0;
      double ms = 0;
      all = nlohmann::json::array();
      for (const auto& [sp, fp] : chosen) {
        const tod::Sequence& s = *sp;
        const tod::Frame& f = *fp;
        const tod::StereoImages im = tod::load_images(s, f);
        PredictRequest req{im.left, im.right, s.params.camera, Eigen::Vector2d::Zero()};
        for (const auto& k : f.left.kp_target.keypoints) req.center += Eigen::Vector2d(k.u, k.v);
        req.center /= static_cast<double>(f.left.kp_target.keypoints.size());
        const Prediction p = predict(ctx, *m.model, m.info.config.model_camera, req, cad ? &*cad : nullptr);
        nlohmann::json j = prediction_json(p);
        j["source"] = s.object + "/" + s.name + "/" + f.id;
        double err = 0;
        for (std::size_t i = 0; i < p.keypoints.size(); ++i)
          err += (p.keypoints[i].xyz - f.left.kp_target.camera_point(i)).norm();
        j["mean_error_mm"] = 1000 * err / static_cast<double>(p.keypoints.size());
        all.push_back(j);
        ms += p.device_ms;
        if (!o->overlay.empty()) {
          std::vector<Eigen::Vector2d> labelled;
          for (const auto& k : f.left.kp_target.keypoints) labelled.emplace_back(k.u, k.v);
          tod::write_image(std::filesystem::path(o->overlay) / (s.object + "_" + s.name + "_" + f.id + ".png"),
                           draw_prediction(req, p, cad ? &*cad : nullptr, labelled));
        }
        progress.update(static_cast<std::int64_t>(++done), static_cast<std::int64_t>(chosen.size()),
                        detail::concat(p.device_ms, " ms device time"));
      }
      progress.finish(detail::concat(ms / static_cast<double>(done), " ms device time per sample"));
      std::printf("%zu frame(s), %.2f ms device time per sample\n", done, ms / static_cast<double>(done));
    } else {
      KP_REQUIRE(!o->left.empty() && !o->right.empty() && !o->camera.empty(),
                 "predict: give --left, --right and --camera (or --data for a TOD folder)");
      KP_REQUIRE(!o->center.empty() || !o->box.empty(), "predict: give the object's --center U,V or --box X,Y,W,H");
      PredictRequest req{read_image(o->left, ImageMode::color, "the left image"),
                         read_image(o->right, ImageMode::color, "the right image"),
                         tod::read_data_params(o->camera).camera,
                         o->center.empty() ? box_center(o->box[0], o->box[1], o->box[2], o->box[3])
                                           : Eigen::Vector2d(o->center[0], o->center[1])};
      const Prediction p = predict(ctx, *m.model, m.info.config.model_camera, req, cad ? &*cad : nullptr);
      std::printf("%s:\n", o->left.c_str());
      print_prediction(p);
      all = prediction_json(p);
      if (!o->overlay.empty()) {
        tod::write_image(o->overlay, draw_prediction(req, p, cad ? &*cad : nullptr));
        std::printf("overlay: %s\n", o->overlay.c_str());
      }
    }
    if (!o->out.empty()) { write_json_file(o->out, all); }
  });
}

}  // namespace kp::app
