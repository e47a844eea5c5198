// keypose demo: the whole product on data it makes itself. Renders a synthetic glass-bottle scan,
// labels it from its simulated clicks, renders a held-out scan on another texture, trains the
// small config, evaluates against the predict-the-mean baseline and draws predictions. Each step
// is this tool run again as a child (the same code a user runs by hand), logged to
// <out>/logs/<step>.log; a finished step is marked in <out>/.steps and reused by the next run.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "apps/child_process.h"
#include "apps/commands.h"
#include "apps/json_file.h"
#include "engine/error.h"
#include "keypose/data/atomic_file.h"

namespace kp::app {

namespace {

namespace fs = std::filesystem;

constexpr const char* kStepUnfinished = " (the step that writes it did not finish)";

struct DemoOptions {
  std::string out = "demo";
  std::string config = KEYPOSE_SOURCE_DIR "/configs/small_cpu.yaml";
  int frames = 40, heldout_frames = 16, predict_frames = 4;
  std::int64_t steps = -1;
  bool quiet = false, json = false, fresh = false;
};

std::string joined(const std::vector<std::string>& args) {
  std::string s;
  for (const auto& a : args) s += (s.empty() ? "" : " ") + a;
  return s;
}

// The steps in order. A step is reused when its marker holds the same command line and no earlier
// step ran in this invocation (an earlier step's new output invalidates everything after it).
class Steps {
 public:
  // Step lines go to `say` (stderr under --json, so stdout holds only the JSON).
  Steps(fs::path out, std::string device, bool quiet, int total, std::FILE* say)
      : out_(std::move(out)), device_(std::move(device)), quiet_(quiet), total_(total), say_(say), exe_(self_executable()) {
    fs::create_directories(out_ / ".steps");
    fs::create_directories(out_ / "logs");
  }

  // Runs `keypose args...` unless reused. `outputs` are removed before a run (a half-finished one
  // is not trusted), except that with a `resume` flag an earlier run of the same `resume_key`
  // (the command without what may change, such as --steps) is continued from its checkpoint.
  void run(const std::string& name, const std::string& title, std::vector<std::string> args,
           const std::vector<fs::path>& outputs, const std::string& resume = "", const std::string& resume_key = "") {
    ++number_;
    if (!device_.empty()) args.insert(args.begin(), {"--device", device_});
    const fs::path marker = out_ / ".steps" / (name + ".done");
    const fs::path log = out_ / "logs" / (name + ".log");
    const std::string key = joined(args);
    std::fprintf(say_, "\n[%d/%d] %s\n", number_, total_, title.c_str());
    std::fflush(say_);
    if (!upstream_ran_ && fs::exists(marker) && read_text(marker) == key) {
      std::fprintf(say_, "      reused: finished by an earlier run (delete %s to redo it)\n", marker.string().c_str());
      return;
    }
    fs::remove(marker);
    const fs::path started = out_ / ".steps" / (name + ".started");
    const bool can_resume = !resume.empty() && !upstream_ran_ && !outputs.empty() && fs::exists(outputs[0] / "model.json") &&
                            fs::exists(started) && read_text(started) == resume_key;
    if (!can_resume)
      for (const auto& p : outputs) fs::remove_all(p);
    std::vector<std::string> full = args;
    if (can_resume) {
      full.push_back(resume);
      std::fprintf(say_, "      resuming from the checkpoint in %s\n", outputs[0].string().c_str());
    }
    std::fprintf(say_, "      $ keypose %s\n      log: %s\n", joined(full).c_str(), log.string().c_str());
    std::fflush(say_);
    if (!resume.empty()) write_atomically(started, [&](std::ostream& o) { o << resume_key; });
    const int rc = run_logged(exe_, full, log, quiet_);
    if (rc != 0)
      throw Error(detail::concat("demo step ", number_, " (", name, ": ", title, ") failed with exit status ", rc, last_error(log),
                                 "; its log is ", log.string(), ". Fix the cause and run the demo again: finished steps are reused."));
    write_atomically(marker, [&](std::ostream& o) { o << key; });
    upstream_ran_ = true;
  }

 private:
  // The child's own error line, for the message (under --quiet nothing else of it was shown).
  static std::string last_error(const fs::path& log) {
    std::ifstream in(log);
    std::string line, found;
    while (std::getline(in, line))
      if (line.rfind("keypose: ", 0) == 0 && line.find("error") != std::string::npos) found = line.substr(9);
    return found.empty() ? "" : " (" + found + ")";
  }
  static std::string read_text(const fs::path& p) {
    std::ifstream in(p);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  fs::path out_;
  std::string device_;
  bool quiet_;
  int total_, number_ = 0;
  std::FILE* say_;
  bool upstream_ran_ = false;
  fs::path exe_;
};

std::vector<fs::path> pngs_in(const fs::path& dir) {
  std::vector<fs::path> v;
  if (fs::is_directory(dir))
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().extension() == ".png") v.push_back(e.path());
  std::sort(v.begin(), v.end());
  return v;
}

void run_demo(const DemoOptions& o, const GlobalOptions& g) {
  KP_REQUIRE(fs::exists(o.config), o.config, ": the demo's training config is missing; give --config");
  const fs::path out = fs::absolute(o.out);
  if (o.fresh) fs::remove_all(out / ".steps");
  fs::create_directories(out);
  const fs::path train_scan = out / "scans" / "bottle_wood", heldout = out / "scans" / "bottle_pebbles";
  const fs::path labels = out / "labels", model = out / "model", overlays = out / "overlays";
  const auto p = [](const fs::path& x) { return x.string(); };
  std::FILE* say = o.json ? stderr : stdout;
  Steps steps(out, g.device, o.quiet || o.json, 6, say);

  steps.run("synth-train", detail::concat("render a synthetic scan: a glass bottle on a wood-textured AprilTag board, ", o.frames, " stereo frames"),
            {"synth", "--out", p(train_scan), "--object", "bottle", "--texture", "wood", "--frames", std::to_string(o.frames),
             "--seed", "1", "--no-depth", "--overwrite"},
            {train_scan});
  steps.run("label", "label it: detect tags and board poses, select views, triangulate the simulated clicks, propagate",
            {"label", "run", "--scan", p(train_scan), "--out", p(labels), "--clicks", p(train_scan / "clicks.json"), "--cad",
             p(train_scan / "object.obj"), "--truth", p(train_scan / "truth.json"), "--overwrite"},
            {labels});
  const auto truth = read_json_file(labels / "truth_error.json", kStepUnfinished);
  std::fprintf(say, "      label error against the synthetic truth: mean %.2f mm, max %.2f mm\n", truth["mean_mm"].get<double>(),
              truth["max_mm"].get<double>());

  steps.run("synth-heldout", detail::concat("render a held-out scan: the same bottle on a pebbles texture never seen in training, ",
                                            o.heldout_frames, " frames"),
            {"synth", "--out", p(heldout), "--object", "bottle", "--texture", "pebbles", "--frames",
             std::to_string(o.heldout_frames), "--seed", "2", "--no-depth", "--overwrite"},
            {heldout});
  std::vector<std::string> train{"train", "--config", o.config, "--data", p(labels / "sequence"), "--val", p(heldout),
                                 "--out", p(model)};
  const std::string same_training = joined(train);  // --steps may grow: the run goes on from its checkpoint
  if (o.steps >= 0) train.insert(train.end(), {"--steps", std::to_string(o.steps)});
  steps.run("train", "train the small KeyPose config on the labels (lavapipe: a few minutes)", train, {model}, "--resume",
            same_training);
  steps.run("eval", "evaluate on the held-out scan, against the predict-the-mean baseline",
            {"eval", "--model", p(model), "--data", p(heldout), "--json", p(out / "eval.json"), "--plot",
             p(out / "error_curve.png"), "--baseline", p(labels / "sequence")},
            {out / "eval.json", out / "error_curve.png"});
  steps.run("predict", detail::concat("predict ", o.predict_frames, " held-out frame", o.predict_frames == 1 ? "" : "s",
                                      ": keypoints and the 6D pose from the CAD points"),
            {"predict", "--model", p(model), "--data", p(heldout), "--frames", std::to_string(o.predict_frames), "--cad",
             p(heldout / "object.obj"), "--overlay", p(overlays), "--out", p(out / "predictions.json")},
            {overlays, out / "predictions.json"});

  const auto ev = read_json_file(out / "eval.json", kStepUnfinished);
  const auto& m = ev["overall"];
  const auto& b = ev["baseline"]["overall"];
  const double mae = m["mae_mm"].get<double>(), base = b["mae_mm"].get<double>();
  const auto shots = pngs_in(overlays);
  nlohmann::json summary{
      {"label_error_mm", {{"mean", truth["mean_mm"]}, {"max", truth["max_mm"]}}},
      {"heldout", {{"mae_mm", mae}, {"under_2cm", m["under_2cm"]}, {"auc_10cm", m["auc_10cm"]}}},
      {"baseline", {{"mae_mm", base}, {"under_2cm", b["under_2cm"]}, {"auc_10cm", b["auc_10cm"]}}},
      {"beats_baseline", mae < base},
      {"artefacts",
       {{"overlays", p(overlays)}, {"error_curve", p(out / "error_curve.png")}, {"eval", p(out / "eval.json")},
        {"predictions", p(out / "predictions.json")}, {"model", p(model)}, {"labels", p(labels / "sequence")},
        {"training_scan", p(train_scan)}, {"heldout_scan", p(heldout)}, {"logs", p(out / "logs")}}}};
  write_json_file(out / "summary.json", summary);
  if (o.json) {
    std::printf("%s\n", summary.dump(2).c_str());
    return;
  }
  std::printf("\n== results ==\n");
  std::printf("label error (triangulated vs synthetic truth): mean %.2f mm, max %.2f mm\n", truth["mean_mm"].get<double>(),
              truth["max_mm"].get<double>());
  std::printf("held-out scan, trained model:        MAE %6.2f mm, <2cm %5.1f %%, AUC %.3f\n", mae,
              100 * m["under_2cm"].get<double>(), m["auc_10cm"].get<double>());
  std::printf("held-out scan, predict-the-mean:     MAE %6.2f mm, <2cm %5.1f %%, AUC %.3f\n", base,
              100 * b["under_2cm"].get<double>(), b["auc_10cm"].get<double>());
  std::printf("%s\n", mae < base ? "the model beats the baseline." : "the model does NOT beat the baseline (train longer: --steps).");
  std::printf("\nopen first: %s (predicted keypoints: numbered circles; labels: white crosses; CAD points placed by the predicted pose)\n",
              shots.empty() ? p(overlays).c_str() : shots.front().string().c_str());
  std::printf("then:       %s (cumulative 3D error curve)\n", p(out / "error_curve.png").c_str());
  std::printf("also:       %s  %s  %s\n", p(out / "eval.json").c_str(), p(out / "predictions.json").c_str(),
              p(out / "summary.json").c_str());
  std::printf("            model %s, labels %s, scans %s, logs %s\n", p(model).c_str(), p(labels / "sequence").c_str(),
              p(out / "scans").c_str(), p(out / "logs").c_str());
}

}  // namespace

void add_demo_command(CLI::App& app, const GlobalOptions& global) {
  auto o = std::make_shared<DemoOptions>();
  auto* cmd = app.add_subcommand("demo", "The whole product on synthetic data: synth, label, train, eval, predict");
  cmd->add_option("--out", o->out, "Demo folder (scans, labels, model, plots, overlays, logs)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // scripts/demo.sh gives demo/ first
  cmd->add_option("--config", o->config, "Training config")->check(CLI::ExistingFile);
  cmd->add_option("--frames", o->frames, "Frames of the training scan")->check(CLI::Range(8, 2000));
  cmd->add_option("--heldout-frames", o->heldout_frames, "Frames of the held-out scan")->check(CLI::Range(2, 2000));
  cmd->add_option("--predict-frames", o->predict_frames, "Held-out frames to draw predictions on")->check(CLI::Range(1, 100));
  cmd->add_option("--steps", o->steps, "Training steps (default: the config's)")->check(CLI::Range(std::int64_t{1}, std::int64_t{1000000}));
  cmd->add_flag("--fresh", o->fresh, "Redo every step (ignore what an earlier run finished)");
  cmd->add_flag("--quiet", o->quiet, "Only the step lines and the results (the steps' output stays in the logs)");
  cmd->add_flag("--json", o->json, "Print the results as JSON (also written to <out>/summary.json)");
  cmd->callback([o, &global] { run_demo(*o, global); });
}

}  // namespace kp::app
