// keypose predict: keypoints (UVD in the image, camera-frame XYZ) of the object in a stereo pair,
// around a given centre or box; with a CAD keypoint file also its 6D pose, drawn on an overlay.
// With --data, every frame of TOD folders, cropped at its labelled centroid, or at the --center or
// --box given (for a folder of raw pairs: NNNNNN_L.png, NNNNNN_R.png and data_params.pbtxt).
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>

#include "apps/commands.h"
#include "apps/familiarity_report.h"
#include "apps/json_file.h"
#include "apps/prediction_overlay.h"
#include "apps/progress.h"
#include "core/atomic_file.h"
#include "core/spread_evenly.h"
#include "keypose/data/image_io.h"
#include "keypose/predictor.h"

namespace kp::app {

namespace {

nlohmann::json prediction_json(const Prediction& p) {
  nlohmann::json kps = nlohmann::json::array();
  for (const auto& k : p.keypoints) {
    nlohmann::json kj{{"uvd", {k.uvd_image.x(), k.uvd_image.y(), k.uvd_image.z()}},
                      {"xyz", {k.xyz.x(), k.xyz.y(), k.xyz.z()}},
                      {"uvd_model_camera", {k.uvd_model.x(), k.uvd_model.y(), k.uvd_model.z()}}};
    if (k.spread_px) kj["spread_px"] = *k.spread_px;
    kps.push_back(kj);
  }
  nlohmann::json j{{"keypoints", kps},
                   {"crop", {p.crop_in_image.x, p.crop_in_image.y, p.crop_in_image.width, p.crop_in_image.height}},
                   {"device_ms", p.device_ms}};
  if (p.pose) {
    std::vector<double> m;
    for (int i = 0; i < 16; ++i) m.push_back(p.pose->object_to_camera(i / 4, i % 4));
    j["pose"] = {{"object_to_camera", m}, {"rms_m", p.pose->rms_m}, {"determined", p.pose->determined}};
  }
  if (p.familiarity) j["familiarity"] = familiarity_json(*p.familiarity);
  j["mirror_averaged"] = p.mirror_averaged;
  return j;
}

void print_prediction(const Prediction& p) {
  for (std::size_t i = 0; i < p.keypoints.size(); ++i) {
    const auto& k = p.keypoints[i];
    std::printf("  kp %zu  uvd (%8.2f %8.2f %7.2f) px   xyz (%7.4f %7.4f %7.4f) m", i, k.uvd_image.x(), k.uvd_image.y(),
                k.uvd_image.z(), k.xyz.x(), k.xyz.y(), k.xyz.z());
    if (k.spread_px) std::printf("   spread %.1f px", *k.spread_px);
    std::printf("\n");
  }
  if (p.pose) {
    const auto& t = p.pose->object_to_camera;
    std::printf("  pose: translation (%.4f %.4f %.4f) m, keypoint fit rms %.1f mm%s\n", t(0, 3), t(1, 3), t(2, 3),
                1000 * p.pose->rms_m,
                p.pose->determined ? "" : " (fewer than 3 non-collinear keypoints: rotation about their axis unknown)");
  }
  if (p.familiarity && p.familiarity->unfamiliar())
    std::printf("  warning: %s\n", familiarity_warning(*p.familiarity).c_str());
  std::printf("  device time %.2f ms\n", p.device_ms);
}

// Raw little-endian float32 arrays and their shapes, for checking another runtime against this one.
void save_tensors(const std::filesystem::path& dir, const NetworkTensors& t, const ModelSpec& spec) {
  std::filesystem::create_directories(dir);
  auto raw = [&](const std::string& name, const std::vector<float>& v) {
    write_atomically(dir / name, [&](std::ostream& os) {
      os.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(float)));
    });
  };
  raw("input.f32", t.input);
  raw("uvd.f32", t.uvd);
  write_json_file(dir / "tensors.json",
                  {{"input", {t.samples, 6, spec.crop_height, spec.crop_width}}, {"uvd", {t.samples, spec.num_kp, 3}}});
}

std::optional<cv::Rect2d> given_box(const std::vector<double>& box) {
  if (box.empty()) return std::nullopt;
  return cv::Rect2d(box[0], box[1], box[2], box[3]);
}

// The crop centre of --center U,V or --box X,Y,W,H, if given.
std::optional<Eigen::Vector2d> given_center(const std::vector<double>& center, const std::vector<double>& box) {
  if (!center.empty()) return Eigen::Vector2d(center[0], center[1]);
  if (!box.empty()) return box_center(box[0], box[1], box[2], box[3]);
  return std::nullopt;
}

}  // namespace

void add_predict_command(CLI::App& app, const GlobalOptions& global) {
  struct Options {
    std::string model, left, right, camera, cad, out, overlay, save_tensors;
    std::vector<double> center, box;
    std::vector<std::string> data;
    int frames = 0, batch = 8;
    bool quiet = false, mirror_average = false, no_familiarity_check = false;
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
  cmd->add_option("--data", o->data,
                  "Batch mode: every frame of these TOD folders, labelled or raw pairs (NNNNNN_L.png, NNNNNN_R.png, "
                  "data_params.pbtxt); the crop at each frame's labelled centroid, or at --center / --box for all")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--cad", o->cad, "CAD keypoint file (.obj): adds the 6D pose")->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out, "Write the predictions as JSON");
  cmd->add_option("--overlay", o->overlay, "Overlay PNG (batch mode: a folder of them)");
  cmd->add_option("--frames", o->frames, "Batch mode: only this many frames, spread evenly (default: all)")
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--save-tensors", o->save_tensors,
                  "Batch mode: write the network's inputs and outputs here (input.f32, uvd.f32, tensors.json)");
  cmd->add_option("--batch", o->batch, "Batch mode: crops per forward pass")->check(CLI::Range(1, 4096));
  cmd->add_flag("--mirror-average", o->mirror_average,
                "Test-time mirroring: also predict on the mirror image (left and right swapped and flipped) and "
                "average the two; twice the forward passes (keypose eval --mirror-average measures the gain)");
  cmd->add_flag("--no-familiarity-check", o->no_familiarity_check,
                "Skip the check that each crop is like the training data (it predicts the mirror image too: twice "
                "the forward passes, shared with --mirror-average)");
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->callback([o, &global] {
    KP_REQUIRE(!o->mirror_average || o->save_tensors.empty(),
               "predict: --save-tensors records one forward pass; leave out --mirror-average");
    Predictor predictor(
        o->model, {global.device, o->cad, o->mirror_average, !o->no_familiarity_check && o->save_tensors.empty()});
    if (const FamiliarityFile& f = predictor.familiarity(); !f.note.empty() && (f.stale || !o->quiet))
      std::fprintf(stderr, "note: %s\n", f.note.c_str());
    std::size_t unfamiliar = 0;
    const CadModel* cad = predictor.cad() ? &*predictor.cad() : nullptr;
    nlohmann::json all;
    if (!o->data.empty()) {
      const tod::Dataset d = tod::read_dataset({o->data.begin(), o->data.end()}, tod::Labels::optional);
      for (const auto& p : d.problems) std::fprintf(stderr, "skipped: %s\n", p.c_str());
      const std::optional<Eigen::Vector2d> given = given_center(o->center, o->box);
      if (!o->overlay.empty()) std::filesystem::create_directories(o->overlay);
      // Every frame, or --frames of them spread evenly over the folders.
      std::vector<std::pair<const tod::Sequence*, const tod::Frame*>> chosen;
      for (const auto& s : d.sequences)
        for (const auto& f : s.frames) chosen.emplace_back(&s, &f);
      KP_REQUIRE(!chosen.empty(), "predict: no frames in the --data folders");
      chosen = spread_evenly(std::move(chosen), static_cast<std::size_t>(o->frames));
      NetworkTensors tensors;
      Progress progress("predict", o->quiet);
      std::size_t done = 0;
      double ms = 0;
      all = nlohmann::json::array();
      // --batch crops per forward pass; the images of one batch only are held at a time.
      for (std::size_t first = 0; first < chosen.size(); first += static_cast<std::size_t>(o->batch)) {
        const std::size_t count = std::min(chosen.size() - first, static_cast<std::size_t>(o->batch));
        std::vector<PredictRequest> reqs;
        for (std::size_t i = first; i < first + count; ++i) {
          const auto& [s, f] = chosen[i];
          const tod::StereoImages im = tod::load_images(*s, *f);
          PredictRequest req{im.left, im.right, s->params.camera, Eigen::Vector2d::Zero()};
          if (given) {
            req.center = *given;
          } else {
            KP_REQUIRE(f->labelled, f->left_image.string(),
                       ": an unlabelled frame has no keypoints to centre the crop on; give the object's --center "
                       "U,V or --box X,Y,W,H in the left image (used for every frame)");
            req.center = f->left.kp_target.centroid();
          }
          reqs.push_back(std::move(req));
        }
        const std::vector<Prediction> ps = predictor.predict(reqs, o->save_tensors.empty() ? nullptr : &tensors);
        for (std::size_t b = 0; b < count; ++b) {
          const auto& [s, f] = chosen[first + b];
          const Prediction& p = ps[b];
          nlohmann::json j = prediction_json(p);
          j["source"] = s->object + "/" + s->name + "/" + f->id;
          j["device_ms"] = p.device_ms / static_cast<double>(count);  // the pass's time, shared by its crops
          if (f->labelled) {
            double err = 0;
            for (std::size_t i = 0; i < p.keypoints.size(); ++i)
              err += (p.keypoints[i].xyz - f->left.kp_target.camera_point(i)).norm();
            j["mean_error_mm"] = 1000 * err / static_cast<double>(p.keypoints.size());
          }
          all.push_back(j);
          if (p.familiarity && p.familiarity->unfamiliar()) {
            ++unfamiliar;
            progress.note(
                detail::concat("warning: ", j["source"].get<std::string>(), ": ", familiarity_warning(*p.familiarity)));
          }
          if (!o->overlay.empty()) {
            std::vector<Eigen::Vector2d> labelled;
            for (const auto& k : f->left.kp_target.keypoints) labelled.emplace_back(k.u, k.v);
            tod::write_image(std::filesystem::path(o->overlay) / (s->object + "_" + s->name + "_" + f->id + ".png"),
                             draw_prediction(reqs[b], p, cad, labelled, given_box(o->box)));
          }
        }
        ms += ps.front().device_ms;
        done += count;
        progress.update(
            static_cast<std::int64_t>(done), static_cast<std::int64_t>(chosen.size()),
            detail::concat(ps.front().device_ms / static_cast<double>(count), " ms device time per sample"));
      }
      progress.finish(detail::concat(ms / static_cast<double>(done), " ms device time per sample"));
      std::printf("%zu frame(s), %.2f ms device time per sample\n", done, ms / static_cast<double>(done));
      if (predictor.familiarity().check)
        std::printf("%zu of %zu frame(s) unlike the training data (familiarity check)\n", unfamiliar, done);
      if (!o->save_tensors.empty()) save_tensors(o->save_tensors, tensors, predictor.spec());
    } else {
      KP_REQUIRE(!o->left.empty() && !o->right.empty() && !o->camera.empty(),
                 "predict: give --left, --right and --camera (or --data for a TOD folder)");
      const std::optional<Eigen::Vector2d> given = given_center(o->center, o->box);
      KP_REQUIRE(given, "predict: give the object's --center U,V or --box X,Y,W,H");
      PredictRequest req{read_image(o->left, ImageMode::color, "the left image"),
                         read_image(o->right, ImageMode::color, "the right image"),
                         tod::read_data_params(o->camera).camera, *given};
      const Prediction p = predictor.predict(req);
      std::printf("%s:\n", o->left.c_str());
      print_prediction(p);
      all = prediction_json(p);
      if (!o->overlay.empty()) {
        tod::write_image(o->overlay, draw_prediction(req, p, cad, {}, given_box(o->box)));
        std::printf("overlay: %s\n", o->overlay.c_str());
      }
    }
    if (!o->out.empty()) { write_json_file(o->out, all); }
  });
}

}  // namespace kp::app
