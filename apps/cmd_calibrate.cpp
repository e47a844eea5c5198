// keypose calibrate: the familiarity check of a trained model, fitted to its training frames and
// written into the model folder (familiarity.json; keypose train does this itself at its end).
// For a model from before the check, or after moving it to other training data.
#include <cstdio>

#include "apps/commands.h"
#include "apps/familiarity_report.h"
#include "core/error.h"
#include "keypose/data/split.h"

namespace kp::app {

void add_calibrate_command(CLI::App& app, const GlobalOptions& global) {
  struct Options {
    std::string model, split;
    std::vector<std::string> data;
    int batch = 16;
    bool quiet = false;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = app.add_subcommand(
      "calibrate",
      "Fit a model's familiarity check (predict's \"unlike the training data\" warning) to its training frames");
  cmd->add_option("--model", o->model, "Model folder from keypose train")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--data", o->data, "The model's training folders (or --split)")->check(CLI::ExistingDirectory);
  cmd->add_option("--split", o->split, "A split file: its 'train' set")->check(CLI::ExistingFile);
  cmd->add_option("--batch", o->batch, "Crops per forward pass")->check(CLI::Range(1, 1024));
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->callback([o, &global] {
    std::vector<std::filesystem::path> folders(o->data.begin(), o->data.end());
    if (!o->split.empty()) {
      const auto train = tod::split_set(tod::read_split(o->split), "train", o->split);
      folders.insert(folders.end(), train.begin(), train.end());
    }
    KP_REQUIRE(!folders.empty(), "calibrate: give the model's training data with --data or --split");
    const tod::Dataset training = tod::read_dataset(folders);
    for (const auto& p : training.problems) std::fprintf(stderr, "skipped: %s\n", p.c_str());
    Context ctx({global.device});
    Progress progress("calibrate", o->quiet);
    const bool calibrated = calibrate_model_folder(ctx, o->model, training, o->batch, progress);
    progress.finish(o->model);
    KP_REQUIRE(calibrated, "calibrate: ", o->model, " has no familiarity check now");
    std::printf("familiarity check: %s/%s\n", o->model.c_str(), FamiliarityModel::kFile);
  });
}

}  // namespace kp::app
