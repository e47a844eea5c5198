// keypose eval: the paper's metrics of a trained model on TOD folders (crops at the labelled
// centroid), per object and overall; --plot draws the cumulative error curve.
#include <cstdio>
#include <optional>

#include "apps/commands.h"
#include "apps/error_curve_plot.h"
#include "apps/json_file.h"
#include "apps/progress.h"
#include "apps/report.h"
#include "keypose/checkpoint.h"
#include "keypose/data/split.h"
#include "keypose/evaluate.h"
#include "keypose/evaluate_find.h"
#include "keypose/evaluate_symmetric.h"
#include "keypose/familiarity_frames.h"

namespace kp::app {

namespace {
constexpr int kSymmetricBins = 6;  // 30-degree bins of a symmetric pair's direction in the image
}  // namespace

void add_eval_command(CLI::App& app, const GlobalOptions& global) {
  struct Options {
    std::string model, json, plot, split, set = "test_texture";
    std::vector<std::string> data, baseline;
    std::vector<int> sym;
    int batch = 16;
    bool quiet = false, mirror_average = false, no_familiarity_check = false, find = false;
    FindOptions finder;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = app.add_subcommand("eval", "Evaluate a model: 3D MAE, <2 cm, AUC, UV and disparity errors");
  cmd->add_option("--model", o->model, "Model folder from keypose train")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--data", o->data, "TOD folders to evaluate on (or --split)")->check(CLI::ExistingDirectory);
  cmd->add_option(
         "--split", o->split,
         "A split file: evaluates on its --set and scores the baseline from its 'train' set unless --baseline is given")
      ->check(CLI::ExistingFile);
  cmd->add_option("--set", o->set, "The split's set to evaluate: test_texture (default), test_instance, val or train");
  cmd->add_option("--json", o->json, "Write the metrics as JSON to this file");
  cmd->add_option("--plot", o->plot, "Write the cumulative 3D error curve as a PNG");
  cmd->add_option("--baseline", o->baseline, "Training folders: also score the predict-the-mean baseline")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--batch", o->batch, "Batch size")->check(CLI::Range(1, 1024));
  cmd->add_option("--sym", o->sym,
                  "Score each frame in its best keypoint order under this symmetry (keypoint indices a turn of the "
                  "object permutes, as the config's sym) instead of the model's: to score a model trained "
                  "without the permutation loss as one trained with it")
      ->delimiter(',');
  cmd->add_flag("--mirror-average", o->mirror_average,
                "Test-time mirroring: also predict every frame mirrored (left and right swapped and flipped, as "
                "training mirrors) and average the two predictions; twice the forward passes");
  cmd->add_flag("--no-familiarity-check", o->no_familiarity_check,
                "Skip counting the frames unlike the training data (the check predicts each frame's mirror image too)");
  cmd->add_flag("--find", o->find,
                "Also score crops placed by the finder (no labels: keypose predict without a box) and the finder "
                "itself: frames found, found centre against the labelled centroid, false finds on the sequences' "
                "object-free frames (object_free/)");
  cmd->add_option("--min-score", o->finder.min_score,
                  "With --find: the peak of the finder's map a found object needs (0..1)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->callback([o, &global] {
    KP_REQUIRE(!o->data.empty() || !o->split.empty(), "eval: give the data with --data or --split");
    std::vector<std::filesystem::path> folders(o->data.begin(), o->data.end()),
        baseline(o->baseline.begin(), o->baseline.end());
    if (!o->split.empty()) {
      const tod::Split split = tod::read_split(o->split);
      if (folders.empty()) folders = tod::split_set(split, o->set, o->split);
      if (baseline.empty()) baseline = tod::split_set(split, "train", o->split);
    }
    Context ctx({global.device});
    LoadedModel m = load_model(ctx, o->model);
    KP_REQUIRE(!o->find || !m.info.spec.densefusion, "eval --find: the model in ", o->model,
               " is the RGB-D baseline (network: densefusion), which has no finder");
    KP_REQUIRE(!o->find || m.info.spec.find_head, "eval --find: the model in ", o->model,
               " has no finder's head (it was trained without loss_find); train one with loss_find and "
               "negative_crops (README, 'Without a box')");
    // The object's symmetry the scores allow (the model's own unless --sym names another).
    TrainConfig scoring = m.info.config;
    if (!o->sym.empty()) {
      for (int k : o->sym)
        KP_REQUIRE(k >= 0 && k < m.info.spec.num_kp, "eval --sym: keypoint ", k, " is outside [0, ", m.info.spec.num_kp,
                   "): the model in ", o->model, " has ", m.info.spec.num_kp, " keypoints");
      scoring.model.sym = o->sym;
    }
    const tod::Dataset data = tod::read_dataset(folders);
    for (const auto& p : data.problems) std::fprintf(stderr, "skipped: %s\n", p.c_str());
    Progress progress("eval", o->quiet);
    EvalCrops crops;
    crops.mirror_average = o->mirror_average;
    const EvalReport r = evaluate(
        ctx, *m.model, data, scoring, o->batch,
        [&](std::size_t done, std::size_t total) {
          progress.update(static_cast<std::int64_t>(done), static_cast<std::int64_t>(total), "crops");
        },
        crops);
    progress.finish(detail::concat(r.ms_per_sample, " ms per frame"));
    for (const auto& u : r.unmirrored)
      std::fprintf(stderr, "not mirrored (its mirrored crop leaves the image): %s\n", u.c_str());
    print_report(r, detail::concat("model ", o->model, " (step ", m.info.step, ")",
                                   o->mirror_average ? ", test-time mirroring" : "")
                        .c_str());
    nlohmann::json j = report_json(r);
    j["mirror_average"] = o->mirror_average;
    j["scored_sym"] = scoring.model.sym;
    if (scoring.model.sym.size() >= 2 && !r.keypoints.empty())
      j["symmetric_spread"] = symmetric_spread(r, scoring.model.sym);
    if (scoring.model.sym.size() == 2 && !r.keypoints.empty()) {
      const auto bins = symmetric_by_direction(r, scoring.model.sym, kSymmetricBins);
      print_symmetric_bins(bins, scoring.model.sym);
      for (const auto& b : bins) {
        nlohmann::json e{{"from_deg", b.from_deg}, {"to_deg", b.to_deg}, {"samples", b.samples}};
        e["spread"] = b.samples ? nlohmann::json(b.spread) : nlohmann::json();
        e["pair_mae_mm"] = b.samples ? nlohmann::json(b.pair_mae_mm) : nlohmann::json();
        e["direction_error_deg"] = b.samples ? nlohmann::json(b.direction_error_deg) : nlohmann::json();
        j["symmetric_by_direction"].push_back(e);
      }
    }
    if (!o->no_familiarity_check && m.info.spec.densefusion && !o->quiet)
      std::fprintf(stderr,
                   "note: no familiarity check: it compares KeyPose's trunk layers, and this model is the "
                   "RGB-D baseline\n");
    if (!o->no_familiarity_check && !m.info.spec.densefusion) {
      const FamiliarityFile f = FamiliarityModel::load(o->model, m.info.step, m.info.spec.dilations.size());
      if (!f.check) {
        std::fprintf(stderr, "note: %s\n", f.note.c_str());
      } else {
        Progress checking("familiarity", o->quiet);
        const auto frames = measure_frames(
            ctx, keypose_network(*m.model, "the familiarity check"), m.info.config.model_camera,
            m.info.config.model.sym, data, 0, o->batch, [&](std::size_t done, std::size_t total) {
              checking.update(static_cast<std::int64_t>(done), static_cast<std::int64_t>(total), "frames");
            });
        nlohmann::json flagged = nlohmann::json::array();
        for (const auto& fr : frames)
          if (f.check->score(fr.measure).unfamiliar()) flagged.push_back(fr.source);
        checking.finish(detail::concat(flagged.size(), " of ", frames.size(), " unlike the training data"));
        const double share =
            frames.empty() ? 0 : static_cast<double>(flagged.size()) / static_cast<double>(frames.size());
        std::printf("\nfamiliarity check: %zu of %zu frames (%.1f %%) unlike the training data%s\n", flagged.size(),
                    frames.size(), 100 * share, flagged.empty() ? "" : ": their keypoints may be far off");
        j["familiarity"] = {{"checked", frames.size()},
                            {"unfamiliar", flagged.size()},
                            {"share", share},
                            {"unfamiliar_frames", flagged}};
      }
    }
    if (o->find) {
      Progress finding("find", o->quiet);
      std::set<std::string> skip;  // the frames the edge rule left out ("<source>: why")
      for (const std::string& d : r.dropped) skip.insert(d.substr(0, d.find(": ")));
      const FindReport fr = evaluate_found(ctx, keypose_network(*m.model, "eval --find"), data, scoring, o->batch,
                                           o->finder, skip, [&](std::size_t done, std::size_t total) {
                                             finding.update(static_cast<std::int64_t>(done),
                                                            static_cast<std::int64_t>(total), "pairs searched");
                                           });
      finding.finish(detail::concat(fr.ms_per_frame, " ms search per frame"));
      print_find_report(fr, o->finder.min_score);
      j["found_crops"] = find_report_json(fr);
      j["found_crops"]["finder"]["min_score"] = o->finder.min_score;
    }
    std::optional<EvalReport> b;
    if (!baseline.empty()) {
      const tod::Dataset train = tod::read_dataset(baseline);
      b = evaluate_mean_baseline(train, data, scoring, m.info.spec.num_kp);
      print_report(*b, "\npredict-the-mean baseline:");
      j["baseline"] = report_json(*b);
    }
    if (!o->json.empty()) { write_json_file(o->json, j); }
    if (!o->plot.empty()) {
      plot_error_curves(r, o->plot, b ? &*b : nullptr);
      std::printf("error curve: %s\n", o->plot.c_str());
    }
  });
}

}  // namespace kp::app
