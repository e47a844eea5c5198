// keypose ablate: the paper's ablation study on one corpus. From one base config it trains each
// variant (mono, late fusion, no projection loss, direct regression, the full model, two larger
// crops, and for a symmetric object no permutation loss) at every seed with everything else equal,
// evaluates each on the held-out texture, the held-out instance and the real frames, draws its
// predictions on a few held-out frames, and writes one table (Markdown and JSON: the seeds'
// mean, min and max of MAE, <2 cm, AUC, UV, disparity and the 3D error's 90th / 99th percentile)
// and one error-curve plot per set with every variant. Each training and evaluation is a step of
// apps/child_steps.h: a rerun reuses what is finished and resumes an interrupted training.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "apps/child_steps.h"
#include "apps/commands.h"
#include "apps/config_file.h"
#include "apps/error_curve_plot.h"
#include "apps/json_file.h"
#include "apps/resources.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/fnv1a.h"
#include "keypose/data/split.h"

namespace kp::app {

namespace {

namespace fs = std::filesystem;

struct Variant {
  std::string name, what;
  std::function<void(TrainConfig&)> apply;
  // Whether the variant changes anything of this base (no_sym: only a base with symmetric keypoints;
  // KeyPose's parts: only a KeyPose base), and why not, for the refusal.
  std::function<bool(const ModelConfig&)> applies = [](const ModelConfig&) { return true; };
  std::string why_not;
  bool on_request = false;  // run only when --variants names it (the RGB-D baselines: they need depth)
};

// The paper's RGB-D baseline in place of the base's network (keypose/densefusion.h), at the size of
// configs/densefusion_cpu.yaml: DenseFusion's 500 points, its point layers at a quarter of its width.
void densefusion(TrainConfig& c, tod::DepthSource depth) {
  ModelConfig& m = c.model;
  m.network = ModelConfig::Network::densefusion;
  m.depth = depth;
  m.num_points = 500;
  m.global_features = 256;
  m.loss_find = 0;  // the finder is KeyPose's, and the crops away from the object train only it
  c.augment.negative_crops = 0;
}
bool is_keypose(const ModelConfig& m) { return m.network == ModelConfig::Network::keypose; }
constexpr const char* kKeyPosePart = "it is a part of KeyPose's network, and the base is the RGB-D baseline";

// A crop `scale` times the base's, in whole multiples of 8 px, the right crop's offset kept.
void scale_crop(ModelConfig& m, double scale) {
  const auto round8 = [&](int v) { return std::max(8, static_cast<int>(std::lround(v * scale / 8.0)) * 8); };
  m.crop_width = round8(m.crop_width);
  m.crop_height = round8(m.crop_height);
}

// The paper's columns (its "Ablation study for architecture and loss functions" and "on size of
// crop region"), each from the base config with one part changed.
const std::vector<Variant>& variants() {
  static const std::vector<Variant> v{
      {"full",
       "the base config unchanged (the default, ablation_cpu.yaml: early fusion, integral head, projection loss)",
       [](TrainConfig&) {}},
      {"mono", "the left image only", [](TrainConfig& c) { c.model.use_stereo = false; }, is_keypose, kKeyPosePart},
      {"late_fusion", "a siamese trunk per image, disparity from the two u values",
       [](TrainConfig& c) { c.model.late_fusion = true; }, is_keypose, kKeyPosePart},
      {"no_projection", "without the projection loss", [](TrainConfig& c) { c.model.loss_proj = 0; }},
      {"regression", "direct regression instead of the integral head",
       [](TrainConfig& c) { c.model.use_regress = true; }, is_keypose, kKeyPosePart},
      {"crop_1.5x", "crops 1.5 times the base's", [](TrainConfig& c) { scale_crop(c.model, 1.5); }},
      {"crop_2x", "crops twice the base's", [](TrainConfig& c) { scale_crop(c.model, 2.0); }},
      {"no_sym", "without the permutation loss (sym: [0]: the keypoints in their labelled order only)",
       [](TrainConfig& c) { c.model.sym = {0}; }, [](const ModelConfig& m) { return m.sym.size() >= 2; },
       "it has no symmetric keypoints (sym) to switch off"},
      {"densefusion_sensor", "DenseFusion on RGB-D, the sensor's depth of the glass (the paper's comparison)",
       [](TrainConfig& c) { densefusion(c, tod::DepthSource::sensor); }, is_keypose, "it is already the RGB-D baseline",
       true},
      {"densefusion_opaque", "DenseFusion on RGB-D, the opaque twin's depth (the paper's ground-truth depth)",
       [](TrainConfig& c) { densefusion(c, tod::DepthSource::opaque); }, is_keypose, "it is already the RGB-D baseline",
       true},
  };
  return v;
}

std::vector<std::string> variant_names() {
  std::vector<std::string> n;
  for (const auto& v : variants()) n.push_back(v.name);
  return n;
}

constexpr int kOverlayFrames = 3;

const char* const kMetrics[] = {"mae_mm", "under_2cm", "auc_10cm", "uv_mae_px", "disparity_mae_px", "p90_mm", "p99_mm"};

// Mean, min and max over the seeds of each metric, and the frames scored (none: the edge rule
// dropped every frame, the crop does not fit the set's images).
nlohmann::json over_seeds(const std::vector<nlohmann::json>& evals) {
  nlohmann::json j{{"frames", evals.front()["overall"]["samples"]}};
  if (j["frames"].get<int>() == 0) return j;
  for (const char* m : kMetrics) {
    double sum = 0, lo = 1e300, hi = -1e300;
    for (const auto& e : evals) {
      const double x = e["overall"][m].get<double>();
      sum += x;
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
    j["mean"][m] = sum / static_cast<double>(evals.size());
    j["min"][m] = lo;
    j["max"][m] = hi;
  }
  return j;
}

// For a symmetric base: the mean 3D error of its symmetric keypoints (sym) and of the others, and
// how far apart the symmetric ones are predicted against labelled (eval's symmetric_spread; 0:
// collapsed onto one point) and, for a pair, the angle between the predicted and the labelled
// pair in the image (eval's symmetric_by_direction over its samples: 0 when the prediction turns
// with the object, 45 when blind to its turn), over the seeds: what the permutation loss's study
// reads. Null when the edge rule dropped every frame (the crop does not fit).
nlohmann::json symmetric_keypoints(const std::vector<nlohmann::json>& evals, const std::vector<int>& sym,
                                   const std::string& variant) {
  double on = 0, off = 0, spread = 0, turned = 0;
  int n_on = 0, n_off = 0, scored = 0, n_turned = 0;
  for (const auto& e : evals) {
    if (e["overall"]["samples"].get<int>() == 0) continue;
    KP_REQUIRE(e.contains("keypoint_mae_mm") && e.contains("symmetric_spread"), "ablate: ", variant,
               "'s evaluation has no per-keypoint errors or spread (written by an older keypose): delete its "
               "runs/*-eval-*.json and run again");
    ++scored;
    spread += e["symmetric_spread"].get<double>();
    if (e.contains("symmetric_by_direction")) {  // a pair (and an evaluation newer than the spread)
      double sum = 0;
      int samples = 0;
      for (const auto& b : e["symmetric_by_direction"]) {
        const int n = b["samples"].get<int>();
        if (n) sum += n * b["direction_error_deg"].get<double>();
        samples += n;
      }
      if (samples) turned += sum / samples, ++n_turned;
    }
    const auto& k = e["keypoint_mae_mm"];
    for (std::size_t i = 0; i < k.size(); ++i) {
      const bool in = std::find(sym.begin(), sym.end(), static_cast<int>(i)) != sym.end();
      (in ? on : off) += k[i].get<double>();
      ++(in ? n_on : n_off);
    }
  }
  if (!scored) return nullptr;
  nlohmann::json j{{"sym", sym},
                   {"symmetric_mm", on / n_on},
                   {"others_mm", nullptr},
                   {"spread", spread / scored},
                   {"direction_error_deg", nullptr}};
  if (n_off) j["others_mm"] = off / n_off;  // null: every keypoint is one of the symmetric ones
  if (n_turned == scored) j["direction_error_deg"] = turned / scored;  // null: not a pair, or an older eval
  return j;
}

std::string markdown(const nlohmann::json& table, const std::vector<std::pair<std::string, std::string>>& sets) {
  std::ostringstream md;
  char cell[96];
  for (const auto& [set, title] : sets) {
    md << "### " << title << "\n\n"
       << "| variant | 3D MAE (mm) | <2 cm | AUC | UV (px) | disparity (px) | 90th pct (mm) | 99th pct (mm) | frames "
          "|\n| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n";
    for (const auto& v : table["variants"]) {
      if (!v["sets"].contains(set)) continue;
      const auto& s = v["sets"][set];
      md << "| " << v["name"].get<std::string>();
      if (s["frames"].get<int>() == 0) {
        md << " | every frame dropped by the edge rule (the crop does not fit) | | | | | | | 0 |\n";
        continue;
      }
      for (const char* m : kMetrics) {
        const double mean = s["mean"][m], lo = s["min"][m], hi = s["max"][m];
        const bool share = std::string(m) == "under_2cm" || std::string(m) == "auc_10cm";
        if (v["seeds"].size() > 1)
          std::snprintf(cell, sizeof cell, share ? "%.3f (%.3f-%.3f)" : "%.2f (%.2f-%.2f)", mean, lo, hi);
        else
          std::snprintf(cell, sizeof cell, share ? "%.3f" : "%.2f", mean);
        md << " | " << cell;
      }
      md << " | " << s["frames"].get<int>() << " |\n";
    }
    if (table["baseline"].contains(set)) {
      const auto& b = table["baseline"][set];
      std::snprintf(cell, sizeof cell, "| predict the mean | %.2f | %.3f | %.3f | %.2f | %.2f | | | |\n",
                    b["mae_mm"].get<double>(), b["under_2cm"].get<double>(), b["auc_10cm"].get<double>(),
                    b["uv_mae_px"].get<double>(), b["disparity_mae_px"].get<double>());
      md << cell;
    }
    md << "\n";
    if (table.contains("sym")) {
      md << "Symmetric keypoints " << table["sym"].dump() << " against the others, mean 3D error (mm), every "
         << "variant scored in its best order under the symmetry; the spread is their predicted distance apart "
         << "over the labelled (0: collapsed onto one point); the direction error, for a pair, the angle between "
         << "the predicted and the labelled pair in the image (0: the prediction turns with the object; 45: blind "
         << "to its turn):\n\n| variant | symmetric | others | spread | direction error (deg) |\n| --- "
         << "| ---: | ---: | ---: | ---: |\n";
      for (const auto& v : table["variants"]) {
        if (!v["sets"].contains(set) || !v["sets"][set].contains("symmetric_keypoints")) continue;
        const auto& k = v["sets"][set]["symmetric_keypoints"];
        std::snprintf(cell, sizeof cell, "| %s | %.2f | ", v["name"].get<std::string>().c_str(),
                      k["symmetric_mm"].get<double>());
        md << cell;
        if (k["others_mm"].is_null()) {
          md << "none | ";
        } else {
          std::snprintf(cell, sizeof cell, "%.2f | ", k["others_mm"].get<double>());
          md << cell;
        }
        std::snprintf(cell, sizeof cell, "%.2f | ", k["spread"].get<double>());
        md << cell;
        if (k["direction_error_deg"].is_null()) {
          md << "- |\n";
        } else {
          std::snprintf(cell, sizeof cell, "%.1f |\n", k["direction_error_deg"].get<double>());
          md << cell;
        }
      }
      md << "\n";
    }
  }
  md << "Each value is the mean over the seeds (their min-max in brackets); the 90th and 99th percentiles of\n"
        "the 3D error show the tail.\n";
  return md.str();
}

}  // namespace

void add_ablate_command(CLI::App& app, const GlobalOptions& global) {
  struct Options {
    std::string split, out, config = resource_path("configs/ablation_cpu.yaml"), real = resource_path("tod_sample");
    std::vector<std::string> data, only;
    std::vector<std::uint64_t> seeds{1, 2};
    std::int64_t steps = -1;
    bool quiet = false, json = false, no_real = false;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = app.add_subcommand(
      "ablate", "The paper's ablation study: train and evaluate each variant (mono, late fusion, ...) on one corpus");
  cmd->add_option("--split", o->split,
                  "The corpus's split file (keypose synth corpus): trains on 'train', "
                  "chooses checkpoints on 'val', evaluates on test_texture and test_instance")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--data", o->data, "More training TOD folders (labelled scans)")->check(CLI::ExistingDirectory);
  cmd->add_option("--config", o->config,
                  "The base config every variant changes one part of (default: "
                  "configs/ablation_cpu.yaml, the CPU recipe with the projection loss on)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out, "Study folder (configs, runs, table, plots, logs)")->required();
  cmd->add_option("--seeds", o->seeds, "Seeds, each variant trained once per seed (default 1 2)")->delimiter(',');
  cmd->add_option("--steps", o->steps, "Training steps instead of the config's (its schedule scaled alike)")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{10000000}));
  cmd->add_option("--variants", o->only,
                  "Variants to run (default all but the RGB-D baselines densefusion_*, which need a corpus with "
                  "--registered-depth: " +
                      joined(variant_names()) + ")")
      ->delimiter(',')
      ->check(CLI::IsMember(variant_names()));
  cmd->add_option("--real", o->real, "Real frames to evaluate on as well (default: the public dataset's sample)")
      ->check(CLI::ExistingDirectory);
  cmd->add_flag("--no-real", o->no_real, "No real-frame evaluation");
  cmd->add_flag("--quiet", o->quiet, "Step lines and the table only");
  cmd->add_flag("--json", o->json, "Print the table as JSON on stdout");
  cmd->callback([o, &global] {
    KP_REQUIRE(!o->seeds.empty(), "ablate: give at least one seed");
    std::vector<std::uint64_t> sorted = o->seeds;
    std::sort(sorted.begin(), sorted.end());
    const auto twice = std::adjacent_find(sorted.begin(), sorted.end());
    KP_REQUIRE(twice == sorted.end(), "ablate: --seeds names seed ", twice == sorted.end() ? 0 : *twice, " twice");
    const fs::path out = fs::absolute(o->out), split = fs::absolute(o->split);
    const tod::Split sets = tod::read_split(split);
    for (const char* set : {"train", "val", "test_texture", "test_instance"})
      tod::split_set(sets, set, split.string());  // refused here, naming the split, before any training
    TrainConfig base = read_config(o->config, global).config;
    if (o->steps > 0) base = with_steps(base, o->steps);
    std::vector<const Variant*> chosen;
    for (const auto& v : variants()) {
      const bool asked = std::find(o->only.begin(), o->only.end(), v.name) != o->only.end();
      KP_REQUIRE(
          !asked || v.applies(base.model), "ablate: ", v.name, " changes nothing of ", o->config,
          v.on_request ? ": it is already the RGB-D baseline" : ": it has no symmetric keypoints (sym) to switch off");
      if (asked || (o->only.empty() && !v.on_request && v.applies(base.model))) chosen.push_back(&v);
      KP_REQUIRE(!asked || !v.on_request || o->no_real, "ablate: ", v.name,
                 " reads registered depth, which the real frames (--real) do not have; pass --no-real");
    }
    // Overlays of each variant's first seed: a few frames of the first held-out-texture scan.
    const fs::path shown = tod::split_set(sets, "test_texture", split.string()).front();

    std::vector<std::pair<std::string, std::string>> eval_sets{{"test_texture", "Held-out texture"},
                                                               {"test_instance", "Held-out instance"}};
    if (!o->no_real) eval_sets.push_back({"real", "Real frames"});
    fs::create_directories(out / "configs");
    std::FILE* say = o->json ? stderr : stdout;
    ChildSteps steps("ablate", out, global.device, global.lenient, o->quiet || o->json,
                     static_cast<int>(chosen.size() * (o->seeds.size() * (1 + eval_sets.size()) + 1)), say);
    nlohmann::json table{{"split", split.string()}, {"base_config", fs::absolute(o->config).string()}};
    // A symmetric base: every variant scored under its symmetry, no_sym too (trained without the
    // permutation loss, it is still an object either order of whose keypoints is right).
    const std::vector<int>& sym = base.model.sym;
    const bool symmetric = sym.size() >= 2;
    std::string sym_arg;
    for (int k : sym) sym_arg += (sym_arg.empty() ? "" : ",") + std::to_string(k);
    if (symmetric) table["sym"] = sym;
    std::map<std::string, std::vector<NamedErrors>> curves;  // per set, one per variant
    std::map<std::string, NamedErrors> baselines;
    for (const Variant* v : chosen) {
      TrainConfig c = base;
      v->apply(c);
      const std::string yaml = to_yaml(c);
      // Named by its content, so that a changed base config trains again instead of reusing the old runs.
      const fs::path config = out / "configs" / (v->name + "-" + fnv1a_hex(yaml).substr(0, 8) + ".yaml");
      if (!fs::exists(config)) write_atomically(config, [&](std::ostream& s) { s << yaml; });
      nlohmann::json row{{"name", v->name}, {"what", v->what}, {"config", config.string()}, {"seeds", o->seeds}};
      std::map<std::string, std::vector<nlohmann::json>> evals;
      for (std::uint64_t seed : o->seeds) {
        steps.begin_chain();  // a variant's runs depend on nothing of the others'
        const std::string run = v->name + "-seed" + std::to_string(seed);
        const fs::path model = out / "runs" / run;
        std::vector<std::string> train{"train", "--config",     config.string(), "--split",           split.string(),
                                       "--out", model.string(), "--seed",        std::to_string(seed)};
        for (const auto& d : o->data) train.insert(train.end(), {"--data", fs::absolute(d).string()});
        steps.run("train-" + run, detail::concat("train ", v->name, " (", v->what, "), seed ", seed), train, {model},
                  "--resume", joined(train));
        for (const auto& [set, title] : eval_sets) {
          const fs::path ev = out / "runs" / (run + "-eval-" + set + ".json");
          std::vector<std::string> eval{"eval",   "--model",   (model / "best").string(), "--split", split.string(),
                                        "--json", ev.string(), "--no-familiarity-check",  "--quiet"};
          if (set == "real")
            eval.insert(eval.end(), {"--data", fs::absolute(o->real).string()});
          else
            eval.insert(eval.end(), {"--set", set});
          if (symmetric) eval.insert(eval.end(), {"--sym", sym_arg});
          std::string lower = title;
          lower[0] = static_cast<char>(std::tolower(lower[0]));
          steps.run("eval-" + run + "-" + set, detail::concat("evaluate ", run, " on the ", lower), eval, {ev});
          evals[set].push_back(read_json_file(ev, " (the step that writes it did not finish)"));
        }
        if (seed != o->seeds.front()) continue;
        const fs::path overlays = out / "overlays" / v->name, predictions = out / "overlays" / (v->name + ".json");
        fs::create_directories(out / "overlays");
        steps.run("overlay-" + run,
                  detail::concat("draw ", run, "'s predictions on ", kOverlayFrames, " frames of ", shown.string()),
                  {"predict", "--model", (model / "best").string(), "--data", shown.string(), "--frames",
                   std::to_string(kOverlayFrames), "--overlay", overlays.string(), "--out", predictions.string(),
                   "--no-familiarity-check", "--quiet"},
                  {overlays, predictions});
        row["overlays"] = overlays.string();
      }
      for (const auto& [set, title] : eval_sets) {
        row["sets"][set] = over_seeds(evals[set]);
        if (symmetric)
          if (const auto k = symmetric_keypoints(evals[set], sym, v->name); !k.is_null())
            row["sets"][set]["symmetric_keypoints"] = k;
        NamedErrors pooled{v->name, {}};
        for (const auto& e : evals[set])
          for (double x : e["errors_mm"]) pooled.errors_mm.push_back(x);
        curves[set].push_back(std::move(pooled));
        // The baseline from the first variant that scored the set: one whose crop fits no frame of
        // it scored the baseline on no frame either.
        if (!table["baseline"].contains(set) && evals[set].front().contains("baseline") &&
            evals[set].front()["baseline"]["overall"]["samples"].get<int>() > 0) {
          const auto& b = evals[set].front()["baseline"];
          table["baseline"][set] = b["overall"];
          baselines[set] = {"predict the mean", b["errors_mm"].get<std::vector<double>>()};
        }
      }
      table["variants"].push_back(row);
    }
    for (const auto& [set, title] : eval_sets) {
      const fs::path png = out / ("error_curves_" + set + ".png");
      plot_compared_error_curves(curves[set], title + ": fraction of keypoints under the 3D error", png,
                                 baselines.count(set) ? &baselines[set] : nullptr);
      table["plots"][set] = png.string();
    }
    const std::string md = markdown(table, eval_sets);
    write_json_file(out / "ablation.json", table);
    write_atomically(out / "ablation.md", [&](std::ostream& s) { s << md; });
    if (o->json) {
      std::printf("%s\n", table.dump(2).c_str());
      return;
    }
    std::printf("\n%s\ntable: %s (and ablation.json); error curves: %s\n", md.c_str(),
                (out / "ablation.md").string().c_str(), (out / "error_curves_*.png").string().c_str());
  });
}

}  // namespace kp::app
