// keypose demo: the whole product on data it makes itself. Renders a synthetic glass-bottle scan
// and labels it from its simulated clicks, renders a small training corpus (several bottle
// instances on many board textures, with a split that holds out textures and an instance),
// trains the CPU recipe on the corpus and the labels, evaluates the best checkpoint on the
// held-out texture and the held-out instance against the predict-the-mean baseline and draws
// predictions on both. Each step
// is this tool run again as a child (the same code a user runs by hand), logged to
// <out>/logs/<step>.log; a finished step is marked in <out>/.steps and reused by the next run.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "apps/child_steps.h"
#include "apps/commands.h"
#include "apps/config_file.h"
#include "apps/json_file.h"
#include "apps/resources.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "keypose/checkpoint.h"
#include "keypose/data/split.h"
#include "synth/corpus.h"
#include "synth/trajectory.h"

namespace kp::app {

namespace {

namespace fs = std::filesystem;

constexpr const char* kStepUnfinished = " (the step that writes it did not finish)";

struct DemoOptions {
  std::string out = "demo";
  std::string config = resource_path("configs/small_cpu.yaml");
  int frames = 40, predict_frames = 4;
  // The corpus: bottles only (one model per category), 480x270 renders (the recipe's model
  // camera is 378x212, so nothing is lost).
  int instances = 3, textures = 28, heldout_textures = 2, poses = 2, corpus_frames = 8, width = 480;
  // Frames of each test scan rendered again without the object, for the finder's false finds
  // (a config with the finder's head only).
  int object_free_frames = 4;
  std::string camera_paths = synth::kDefaultCameraPaths;
  std::string scene = synth::kDefaultScene;
  std::int64_t steps = -1;
  bool quiet = false, json = false, fresh = false;
};

std::vector<fs::path> pngs_in(const fs::path& dir) {
  std::vector<fs::path> v;
  if (fs::is_directory(dir))
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().extension() == ".png") v.push_back(e.path());
  std::sort(v.begin(), v.end());
  return v;
}

// The numbers of one held-out set against the baseline, for the summary.
nlohmann::json heldout_summary(const nlohmann::json& ev) {
  const auto& m = ev["overall"];
  const auto& b = ev["baseline"]["overall"];
  nlohmann::json j{{"model",
                    {{"mae_mm", m["mae_mm"]},
                     {"under_2cm", m["under_2cm"]},
                     {"auc_10cm", m["auc_10cm"]},
                     {"uv_px", m["uv_mae_px"]},
                     {"disparity_px", m["disparity_mae_px"]}}},
                   {"baseline",
                    {{"mae_mm", b["mae_mm"]},
                     {"under_2cm", b["under_2cm"]},
                     {"auc_10cm", b["auc_10cm"]},
                     {"uv_px", b["uv_mae_px"]},
                     {"disparity_px", b["disparity_mae_px"]}}}};
  bool all = true;
  for (const char* k : {"mae_mm", "uv_px", "disparity_px"}) {
    const bool wins = j["model"][k].get<double>() < j["baseline"][k].get<double>();
    j["beats_baseline_on"][k] = wins;
    all = all && wins;
  }
  j["beats_baseline"] = all;
  if (ev.contains("familiarity")) j["unfamiliar_share"] = ev["familiarity"]["share"];
  if (ev.contains("found_crops")) {  // keypose eval --find: the crops placed by the finder
    const auto& f = ev["found_crops"];
    const auto& fi = f["finder"];
    j["found_crops"] = {{"mae_mm", f["overall"]["mae_mm"]},
                        {"frames", fi["frames"]},
                        {"found_share", fi["found_share"]},
                        {"center_median_px", fi["center_median_px"]},
                        {"center_p95_px", fi["center_p95_px"]},
                        {"within_10px", fi["within_10px"]},
                        {"object_free_frames", fi["object_free_frames"]},
                        {"false_find_share", fi["false_find_share"]}};
  }
  return j;
}

void print_heldout(const char* title, const nlohmann::json& h) {
  const auto& m = h["model"];
  const auto& b = h["baseline"];
  std::printf("%s\n", title);
  std::printf("  trained model:     MAE %6.1f mm, <2cm %5.1f %%, AUC %.3f, UV %5.2f px, disparity %5.2f px\n",
              m["mae_mm"].get<double>(), 100 * m["under_2cm"].get<double>(), m["auc_10cm"].get<double>(),
              m["uv_px"].get<double>(), m["disparity_px"].get<double>());
  std::printf("  predict-the-mean:  MAE %6.1f mm, <2cm %5.1f %%, AUC %.3f, UV %5.2f px, disparity %5.2f px\n",
              b["mae_mm"].get<double>(), 100 * b["under_2cm"].get<double>(), b["auc_10cm"].get<double>(),
              b["uv_px"].get<double>(), b["disparity_px"].get<double>());
  std::string lost;
  for (const auto& [k, wins] : h["beats_baseline_on"].items())
    if (!wins.get<bool>()) lost += (lost.empty() ? "" : ", ") + k;
  std::printf("  %s\n", lost.empty() ? "beats the baseline on 3D, image and disparity error."
                                     : ("does NOT beat the baseline on: " + lost + " (train longer: --steps)").c_str());
  if (h.contains("unfamiliar_share"))
    std::printf("  familiarity check: %.0f %% of the frames unlike the training data\n",
                100 * h["unfamiliar_share"].get<double>());
  if (h.contains("found_crops")) {
    const auto& f = h["found_crops"];
    std::printf(
        "  without a box (the finder): found in %.1f %% of %d frames, centre %.1f px from the labelled one "
        "(median; %.0f %% within 10 px), MAE %.1f mm",
        100 * f["found_share"].get<double>(), f["frames"].get<int>(), f["center_median_px"].get<double>(),
        100 * f["within_10px"].get<double>(), f["mae_mm"].is_number() ? f["mae_mm"].get<double>() : NAN);
    if (f["object_free_frames"].get<int>() > 0)
      std::printf("; false finds on %.1f %% of %d object-free frames", 100 * f["false_find_share"].get<double>(),
                  f["object_free_frames"].get<int>());
    std::printf("\n");
  }
}

void run_demo(const DemoOptions& o, const GlobalOptions& g) {
  KP_REQUIRE(fs::exists(o.config), o.config, ": the demo's training config is missing; give --config");
  const fs::path out = fs::absolute(o.out);
  if (o.fresh) fs::remove_all(out / ".steps");
  fs::create_directories(out);
  const fs::path scan = out / "scans" / "bottle_wood", corpus = out / "corpus", split = corpus / "split.json";
  const fs::path labels = out / "labels", model = out / "model", best = model / "best", overlays = out / "overlays";
  const auto p = [](const fs::path& x) { return x.string(); };
  std::FILE* say = o.json ? stderr : stdout;
  ChildSteps steps("demo", out, g.device, g.lenient, o.quiet || o.json, 10, say);
  // A recipe with the finder's head: the corpus gets object-free frames and every evaluation
  // scores the finder's crops beside the labelled ones.
  // A config that does not load is the train step's to report, with its log.
  const bool finder = [&] {
    try {
      return read_config(o.config, g).config.model.loss_find > 0;
    } catch (const Error&) { return false; }
  }();

  steps.run("synth-scan",
            detail::concat("render a synthetic scan to label: a glass bottle on a wood-textured AprilTag board, ",
                           o.frames, " stereo frames"),
            {"synth", "--out", p(scan), "--object", "bottle", "--texture", "wood", "--frames", std::to_string(o.frames),
             "--seed", "1", "--no-depth", "--overwrite"},
            {scan});
  steps.run("label", "label it: detect tags and board poses, select views, triangulate the simulated clicks, propagate",
            {"label", "run", "--scan", p(scan), "--out", p(labels), "--clicks", p(scan / "clicks.json"), "--cad",
             p(scan / "object.obj"), "--truth", p(scan / "truth.json"), "--overwrite"},
            {labels});
  const auto truth = read_json_file(labels / "truth_error.json", kStepUnfinished);
  std::fprintf(say, "      label error against the synthetic truth: mean %.2f mm, max %.2f mm\n",
               truth["mean_mm"].get<double>(), truth["max_mm"].get<double>());

  std::vector<std::string> corpus_args{"synth",
                                       "corpus",
                                       "--out",
                                       p(corpus),
                                       "--objects",
                                       "bottle",
                                       "--instances",
                                       std::to_string(o.instances),
                                       "--heldout-instances",
                                       "1",
                                       "--textures",
                                       std::to_string(o.textures),
                                       "--test-textures",
                                       std::to_string(o.heldout_textures),
                                       "--val-textures",
                                       std::to_string(o.heldout_textures),
                                       "--poses",
                                       std::to_string(o.poses),
                                       "--frames",
                                       std::to_string(o.corpus_frames),
                                       "--width",
                                       std::to_string(o.width),
                                       "--seed",
                                       "1"};
  // Named only when not the default, so that a demo folder from before reuses its corpus and model.
  if (o.camera_paths != synth::kDefaultCameraPaths)
    corpus_args.insert(corpus_args.end(), {"--camera-paths", o.camera_paths});
  // Named unless room, the scene of demo folders from before the option: theirs render again.
  if (o.scene != synth::kEarlierScene) corpus_args.insert(corpus_args.end(), {"--scene", o.scene});
  if (finder) {  // as many frames of each training scan for the finder's hard negatives
    const std::string n = std::to_string(std::min(o.object_free_frames, o.corpus_frames));
    corpus_args.insert(corpus_args.end(), {"--object-free-frames", n, "--hard-negative-frames", n});
  }
  steps.run("corpus",
            detail::concat("render a training corpus: ", o.instances, " bottle instances x ", o.textures,
                           " board textures x ", o.poses, " poses, ", o.corpus_frames, " frames each; ",
                           o.heldout_textures, " texture(s) and one instance held out for testing, ",
                           o.heldout_textures, " texture(s) for validation"),
            corpus_args, {corpus}, "", "", true);
  // The real frames of the public dataset the tool ships, scored beside validation at every
  // validation (the learning curve's red line) and at the end; never trained on nor choosing the
  // checkpoint: another domain.
  const fs::path sample = resource_path("tod_sample"), real_eval = out / "eval_real.json";
  std::vector<std::string> train{"train",   "--config", o.config, "--split", p(split), "--data", p(labels / "sequence"),
                                 "--watch", p(sample),  "--out",  p(model)};
  const std::string same_training = joined(train);  // --steps may grow: the run goes on from its checkpoint
  if (o.steps >= 0) train.insert(train.end(), {"--steps", std::to_string(o.steps)});
  steps.run("train",
            "train the CPU recipe on the corpus and the labels, keeping the checkpoint best on the validation texture "
            "(the real frames scored beside it)",
            train, {model}, "--resume", same_training);
  const tod::Split sets = tod::read_split(split);
  nlohmann::json heldout;
  for (const auto& [set, what] : {std::pair{"test_texture", "texture"}, std::pair{"test_instance", "instance"}}) {
    const fs::path ev = out / ("eval_" + std::string(what) + ".json"),
                   curve = out / ("error_curve_" + std::string(what) + ".png");
    std::vector<std::string> eval{"eval", "--model", p(best), "--split", p(split), "--set",
                                  set,    "--json",  p(ev),   "--plot",  p(curve)};
    if (finder) eval.push_back("--find");
    steps.run(
        std::string("eval-") + what,
        detail::concat("evaluate the best checkpoint on the held-out ", what, " (",
                       tod::split_set(sets, set, p(split)).size(), " scans), against the predict-the-mean baseline",
                       finder ? ", with labelled crops and with the finder's" : ""),
        eval, {ev, curve});
    heldout[what] = heldout_summary(read_json_file(ev, kStepUnfinished));
  }
  for (const auto& [set, what] : {std::pair{"test_texture", "texture"}, std::pair{"test_instance", "instance"}}) {
    const fs::path seq = tod::split_set(sets, set, p(split)).front();
    const fs::path shots = overlays / what, preds = out / ("predictions_" + std::string(what) + ".json");
    steps.run(std::string("predict-") + what,
              detail::concat("predict ", o.predict_frames, " frame", o.predict_frames == 1 ? "" : "s",
                             " of the held-out ", what, ": keypoints and the 6D pose from the CAD points"),
              {"predict", "--model", p(best), "--data", p(seq), "--frames", std::to_string(o.predict_frames), "--cad",
               p(seq / "object.obj"), "--overlay", p(shots), "--out", p(preds)},
              {shots, preds});
  }

  std::vector<std::string> eval_real{"eval",    "--model", p(best),  "--data",    p(sample),
                                     "--split", p(split),  "--json", p(real_eval)};
  if (finder) eval_real.push_back("--find");
  steps.run("eval-real",
            "evaluate the best checkpoint on the real frames of the public dataset (never trained on), against the "
            "predict-the-mean baseline",
            eval_real, {real_eval});
  nlohmann::json real = heldout_summary(read_json_file(real_eval, kStepUnfinished));
  real["frames"] = read_json_file(real_eval, kStepUnfinished)["overall"]["samples"];
  steps.run("predict-real", "predict the real frames: keypoints drawn on each",
            {"predict", "--model", p(best), "--data", p(sample), "--overlay", p(overlays / "real"), "--out",
             p(out / "predictions_real.json")},
            {overlays / "real", out / "predictions_real.json"});

  const auto shots = pngs_in(overlays / "texture");
  nlohmann::json summary{{"label_error_mm", {{"mean", truth["mean_mm"]}, {"max", truth["max_mm"]}}},
                         {"heldout_texture", heldout["texture"]},
                         {"heldout_instance", heldout["instance"]},
                         {"real_frames", real},
                         // true only when both held-out sets beat it on every metric
                         {"beats_baseline", heldout["texture"]["beats_baseline"].get<bool>() &&
                                                heldout["instance"]["beats_baseline"].get<bool>()},
                         {"artefacts",
                          {{"overlays", p(overlays)},
                           {"learning_curve", p(model / "learning_curve.png")},
                           {"error_curves", {p(out / "error_curve_texture.png"), p(out / "error_curve_instance.png")}},
                           {"eval", {p(out / "eval_texture.json"), p(out / "eval_instance.json"), p(real_eval)}},
                           {"model", p(best)},
                           {"labels", p(labels / "sequence")},
                           {"corpus", p(corpus)},
                           {"split", p(split)},
                           {"labelled_scan", p(scan)},
                           {"logs", p(out / "logs")}}}};
  write_json_file(out / "summary.json", summary);
  if (o.json) {
    std::printf("%s\n", summary.dump(2).c_str());
    return;
  }
  std::printf("\n== results ==\n");
  std::printf("label error (triangulated vs synthetic truth): mean %.2f mm, max %.2f mm\n",
              truth["mean_mm"].get<double>(), truth["max_mm"].get<double>());
  print_heldout("held-out texture (the training bottles on a board texture no training scan shows):",
                heldout["texture"]);
  print_heldout("held-out instance (a bottle of another shape and glass, never seen in training):",
                heldout["instance"]);
  print_heldout(
      "real frames, never trained on (3 frames of one real scan of the public dataset: rough numbers; the "
      "synthetic corpus is not yet like the real capture):",
      real);
  std::printf(
      "\nopen first: %s (predicted keypoints: numbered circles; labels: white crosses; CAD points placed by the "
      "predicted pose)\n",
      shots.empty() ? p(overlays).c_str() : shots.front().string().c_str());
  std::printf("then:       %s (training loss and validation errors against the step)\n",
              p(model / "learning_curve.png").c_str());
  std::printf("            %s, %s (cumulative 3D error curves)\n", p(out / "error_curve_texture.png").c_str(),
              p(out / "error_curve_instance.png").c_str());
  std::printf("also:       %s; model %s, labels %s, corpus %s, logs %s\n", p(out / "summary.json").c_str(),
              p(best).c_str(), p(labels / "sequence").c_str(), p(corpus).c_str(), p(out / "logs").c_str());
}

}  // namespace

void add_demo_command(CLI::App& app, const GlobalOptions& global) {
  auto o = std::make_shared<DemoOptions>();
  auto* cmd = app.add_subcommand("demo", "The whole product on synthetic data: synth, label, train, eval, predict");
  cmd->add_option("--out", o->out, "Demo folder (scans, labels, model, plots, overlays, logs)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // scripts/demo.sh gives demo/ first
  cmd->add_option("--config", o->config, "Training config")->check(CLI::ExistingFile);
  cmd->add_option("--frames", o->frames, "Frames of the scan to label")->check(CLI::Range(8, 2000));
  cmd->add_option("--instances", o->instances, "Bottle instances in the corpus (one is held out)")
      ->check(CLI::Range(2, 100));
  cmd->add_option("--textures", o->textures, "Board textures in the corpus (some held out for testing and validation)")
      ->check(CLI::Range(3, 1000));
  cmd->add_option("--heldout-textures", o->heldout_textures,
                  "Textures held out for testing, and as many for validation")
      ->check(CLI::Range(1, 100));
  cmd->add_option("--poses", o->poses, "Object placements per texture")->check(CLI::Range(1, 20));
  cmd->add_option("--corpus-frames", o->corpus_frames, "Stereo frames per corpus scan")->check(CLI::Range(2, 10000));
  cmd->add_option("--object-free-frames", o->object_free_frames,
                  "Frames of each scan rendered again without the object (test scans: the finder's false finds; "
                  "training scans: its hard negatives; a config with loss_find only; at most --corpus-frames; "
                  "default 4)")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--width", o->width, "Corpus image width (the TOD camera's field of view)")
      ->check(CLI::Range(160, 1280));
  cmd->add_option("--camera-paths", o->camera_paths,
                  "The corpus's camera paths: capture or top-down (keypose synth corpus)")
      ->check(CLI::IsMember(synth::camera_path_names()));
  cmd->add_option("--scene", o->scene, "The corpus's scene: booth or room (keypose synth corpus)")
      ->check(CLI::IsMember(synth::scene_names()));
  cmd->add_option("--predict-frames", o->predict_frames, "Frames of each held-out set to draw predictions on")
      ->check(CLI::Range(1, 100));
  cmd->add_option("--steps", o->steps, "Training steps (default: the config's)")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1000000}));
  cmd->add_flag("--fresh", o->fresh, "Redo every step (ignore what an earlier run finished)");
  cmd->add_flag("--quiet", o->quiet, "Only the step lines and the results (the steps' output stays in the logs)");
  cmd->add_flag("--json", o->json, "Print the results as JSON (also written to <out>/summary.json)");
  cmd->callback([o, &global] {
    KP_REQUIRE(2 * o->heldout_textures < o->textures, "demo: --heldout-textures ", o->heldout_textures,
               " leaves no training texture of ", o->textures, " (--textures must exceed twice it)");
    run_demo(*o, global);
  });
}

}  // namespace kp::app
