// keypose predict: keypoints (UVD in the image, camera-frame XYZ) of the object in a stereo pair,
// around a given centre or box, or where the finder finds it (keypose/find.h) when neither is
// given; with a CAD keypoint file also its 6D pose, drawn on an overlay. With --data, every frame
// of TOD folders, cropped at its labelled centroid (found with --find), at the --center or --box
// given, or found (a folder of raw pairs: NNNNNN_L.png, NNNNNN_R.png and data_params.pbtxt).
// A single pair where nothing is found exits with status 3 (kExitNotFound), its JSON saying so.
#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>

#include "apps/commands.h"
#include "apps/familiarity_report.h"
#include "apps/json_file.h"
#include "apps/prediction_overlay.h"
#include "apps/progress.h"
#include "apps/search_overlay.h"
#include "core/atomic_file.h"
#include "core/spread_evenly.h"
#include "keypose/data/depth_io.h"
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

// A search's outcome: found or not, the best place, and each found object's prediction with its
// found centre and score.
nlohmann::json finding_json(const PairFinding& f, double min_score) {
  const FoundObject& b = f.search.best;
  nlohmann::json objects = nlohmann::json::array();
  for (std::size_t i = 0; i < f.predictions.size(); ++i) {
    nlohmann::json j = prediction_json(f.predictions[i]);
    const FoundObject& o = f.search.found[i];
    j["found_center"] = {o.center.x(), o.center.y()};
    j["score"] = o.score;
    objects.push_back(j);
  }
  return {{"found", !f.predictions.empty()},
          {"search",
           {{"best_center", {b.center.x(), b.center.y()}},
            {"best_score", b.score},
            {"min_score", min_score},
            {"device_ms", f.search.device_ms}}},
          {"objects", objects}};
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
    std::string model, left, right, camera, cad, out, overlay, save_tensors, depth;
    std::vector<double> center, box;
    std::vector<std::string> data;
    int frames = 0, batch = 8;
    bool quiet = false, mirror_average = false, no_familiarity_check = false, find = false;
    FindOptions finder;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = app.add_subcommand("predict", "Keypoints (and the 6D pose) of an object in a stereo pair");
  cmd->add_option("--model", o->model, "Model folder from keypose train")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--left", o->left, "Left image")->check(CLI::ExistingFile);
  cmd->add_option("--right", o->right, "Right image")->check(CLI::ExistingFile);
  cmd->add_option("--camera", o->camera, "data_params.pbtxt of the camera")->check(CLI::ExistingFile);
  cmd->add_option("--depth", o->depth,
                  "Depth image registered with the left image (OpenEXR, float metres), for a model that reads depth "
                  "(network: densefusion); with --data each frame's own NNNNNN_Do/Dt.exr is read")
      ->check(CLI::ExistingFile);
  auto* center =
      cmd->add_option("--center", o->center, "Object centre U,V in the left image (px)")->delimiter(',')->expected(2);
  auto* box =
      cmd->add_option("--box", o->box, "Object box X,Y,W,H in the left image (px)")->delimiter(',')->expected(4);
  center->excludes(box);
  cmd->add_option("--data", o->data,
                  "Batch mode: every frame of these TOD folders, labelled or raw pairs (NNNNNN_L.png, NNNNNN_R.png, "
                  "data_params.pbtxt); the crop at each frame's labelled centroid, or at --center / --box for all")
      ->check(CLI::ExistingDirectory);
  cmd->add_flag("--find", o->find,
                "Batch mode: crops placed by the finder for labelled frames too (without --center or --box the "
                "finder places them for unlabelled frames, and for a single pair)");
  cmd->add_flag("--all", o->finder.all, "Finder: every object found at or above --min-score, not only the best");
  cmd->add_option("--min-score", o->finder.min_score,
                  "Finder: the peak of the finder's map a found object needs (1 at a trained object's centre, 0 "
                  "away from objects; below it: not found, exit status 3 for a single pair)")
      ->check(CLI::Range(0.0, 1.0));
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
    KP_REQUIRE(!o->find || (o->center.empty() && o->box.empty()),
               "predict: --find places the crops itself; leave out --center and --box");
    KP_REQUIRE(!o->mirror_average || o->save_tensors.empty(),
               "predict: --save-tensors records one forward pass; leave out --mirror-average");
    Predictor predictor(
        o->model, {global.device, o->cad, o->mirror_average, !o->no_familiarity_check && o->save_tensors.empty()});
    if (const FamiliarityFile& f = predictor.familiarity(); !f.note.empty() && (f.stale || !o->quiet))
      std::fprintf(stderr, "note: %s\n", f.note.c_str());
    KP_REQUIRE(o->depth.empty() || predictor.spec().densefusion,
               "predict: --depth is for a model that reads depth "
               "(network: densefusion); the model in ",
               o->model, " is KeyPose's, which takes the stereo pair alone");
    KP_REQUIRE(o->depth.empty() || o->data.empty(),
               "predict: with --data each frame's own registered depth is "
               "read (NNNNNN_Do.exr or NNNNNN_Dt.exr, as the model's config says); leave out --depth");
    std::size_t unfamiliar = 0, not_found = 0;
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
      // A model that cannot search is refused before any frame, if any frame would be searched.
      if (o->find ||
          (!given && std::any_of(chosen.begin(), chosen.end(), [](const auto& c) { return !c.second->labelled; })))
        predictor.require_finder();
      NetworkTensors tensors;
      Progress progress("predict", o->quiet);
      std::size_t done = 0;
      double ms = 0;
      all = nlohmann::json::array();
      // --batch crops per forward pass; the images of one batch only are held at a time.
      for (std::size_t first = 0; first < chosen.size(); first += static_cast<std::size_t>(o->batch)) {
        const std::size_t count = std::min(chosen.size() - first, static_cast<std::size_t>(o->batch));
        // Each frame cropped at the given centre, at its labels, or where the finder finds the object.
        std::vector<PredictRequest> reqs;
        std::vector<bool> searched;
        for (std::size_t i = first; i < first + count; ++i) {
          const auto& [s, f] = chosen[i];
          const tod::StereoImages im = tod::load_images(*s, *f);
          PredictRequest req{im.left, im.right, s->params.camera, Eigen::Vector2d::Zero()};
          if (predictor.spec().densefusion)
            req.depth = tod::read_depth(tod::depth_path(s->dir, f->id, predictor.model_config().depth), im.left.cols,
                                        im.left.rows);
          searched.push_back(o->find || (!given && !f->labelled));
          if (given)
            req.center = *given;
          else if (!searched.back())
            req.center = f->left.kp_target.centroid();
          reqs.push_back(std::move(req));
        }
        const std::vector<PairOutcome> outcomes =
            predictor.predict_or_find(reqs, searched, o->finder, o->save_tensors.empty() ? nullptr : &tensors);
        const std::size_t centred = static_cast<std::size_t>(std::count(searched.begin(), searched.end(), false));
        // The crops' pass, the search pass, and the found objects' crops (one pass for all of them;
        // each centred prediction, and each found object's, carries its whole pass's time).
        double batch_ms = 0, crops_ms = 0, found_ms = 0;
        for (const PairOutcome& out : outcomes) {
          if (out.at_centre) crops_ms = out.at_centre->device_ms;
          if (!out.finding) continue;
          batch_ms += out.finding->search.device_ms;
          if (!out.finding->predictions.empty()) found_ms = out.finding->predictions.front().device_ms;
        }
        batch_ms += crops_ms + found_ms;
        for (std::size_t b = 0; b < count; ++b) {
          const auto& [s, f] = chosen[first + b];
          const std::string source = s->object + "/" + s->name + "/" + f->id;
          const PairFinding* finding = outcomes[b].finding ? &*outcomes[b].finding : nullptr;
          const Prediction* p = outcomes[b].prediction();
          const Prediction* found = finding ? p : nullptr;
          nlohmann::json j = finding ? finding_json(*finding, o->finder.min_score) : prediction_json(*p);
          j["source"] = source;
          if (!finding) j["device_ms"] = p->device_ms / static_cast<double>(centred);  // shared by the pass
          if (finding && !found) ++not_found;
          if (f->labelled && p) {
            double err = 0;
            for (std::size_t i = 0; i < p->keypoints.size(); ++i)
              err += (p->keypoints[i].xyz - f->left.kp_target.camera_point(i)).norm();
            j["mean_error_mm"] = 1000 * err / static_cast<double>(p->keypoints.size());
          }
          all.push_back(j);
          if (p && p->familiarity && p->familiarity->unfamiliar()) {
            ++unfamiliar;
            progress.note(detail::concat("warning: ", source, ": ", familiarity_warning(*p->familiarity)));
          }
          if (!o->overlay.empty()) {
            std::vector<Eigen::Vector2d> labelled;
            for (const auto& k : f->left.kp_target.keypoints) labelled.emplace_back(k.u, k.v);
            PredictRequest shown = reqs[b];
            if (finding) shown.left = draw_search(reqs[b], finding->search, predictor.spec(), o->finder.min_score);
            tod::write_image(std::filesystem::path(o->overlay) / (s->object + "_" + s->name + "_" + f->id + ".png"),
                             p ? draw_prediction(shown, *p, cad, labelled, given_box(o->box)) : shown.left);
          }
        }
        ms += batch_ms;
        done += count;
        progress.update(static_cast<std::int64_t>(done), static_cast<std::int64_t>(chosen.size()),
                        detail::concat(batch_ms / static_cast<double>(count), " ms device time per sample"));
      }
      progress.finish(detail::concat(ms / static_cast<double>(done), " ms device time per sample"));
      std::printf("%zu frame(s), %.2f ms device time per sample\n", done, ms / static_cast<double>(done));
      if (not_found > 0) std::printf("%zu frame(s): object not found (no crop scored --min-score)\n", not_found);
      if (predictor.familiarity().check)
        std::printf("%zu of %zu frame(s) unlike the training data (familiarity check)\n", unfamiliar, done);
      if (!o->save_tensors.empty()) save_tensors(o->save_tensors, tensors, predictor.spec());
    } else {
      KP_REQUIRE(!o->left.empty() && !o->right.empty() && !o->camera.empty(),
                 "predict: give --left, --right and --camera (or --data for a TOD folder)");
      const std::optional<Eigen::Vector2d> given = given_center(o->center, o->box);
      PredictRequest req{read_image(o->left, ImageMode::color, "the left image"),
                         read_image(o->right, ImageMode::color, "the right image"),
                         tod::read_data_params(o->camera).camera, given.value_or(Eigen::Vector2d::Zero())};
      if (!o->depth.empty()) req.depth = tod::read_depth(o->depth, req.left.cols, req.left.rows);
      if (!given) {
        const PairFinding f = predictor.find(req, o->finder);
        std::printf("%s:\n", o->left.c_str());
        if (f.predictions.empty())
          std::printf(
              "  not found: the best place, (%.1f, %.1f), scores %.3f, under %.3f (--min-score); give the "
              "object's --center U,V or --box X,Y,W,H to crop there\n",
              f.search.best.center.x(), f.search.best.center.y(), f.search.best.score, o->finder.min_score);
        for (std::size_t i = 0; i < f.predictions.size(); ++i) {
          std::printf("  found at (%.1f, %.1f), score %.3f:\n", f.search.found[i].center.x(),
                      f.search.found[i].center.y(), f.search.found[i].score);
          print_prediction(f.predictions[i]);
        }
        std::printf("  search: %.2f ms device time\n", f.search.device_ms);
        if (!o->overlay.empty()) {
          PredictRequest shown = req;
          shown.left = draw_search(req, f.search, predictor.spec(), o->finder.min_score);
          tod::write_image(o->overlay,
                           f.predictions.empty() ? shown.left : draw_prediction(shown, f.predictions.front(), cad));
          std::printf("overlay: %s\n", o->overlay.c_str());
        }
        if (!o->out.empty()) write_json_file(o->out, finding_json(f, o->finder.min_score));
        if (f.predictions.empty()) throw ExitStatus{kExitNotFound};
        return;
      }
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
