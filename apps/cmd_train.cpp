// keypose train: trains a model from a config on TOD folders, validating and checkpointing as it
// goes; --resume continues a run exactly where its last checkpoint left it.
#include <csignal>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/config_file.h"
#include "apps/familiarity_report.h"
#include "apps/learning_curve.h"
#include "apps/mpi_job.h"
#include "apps/progress.h"
#include "apps/report.h"
#include "keypose/checkpoint.h"
#include "keypose/data/split.h"
#include "keypose/trainer.h"

namespace kp::app {

namespace fs = std::filesystem;

namespace {
// Set by SIGINT or SIGTERM: the trainer finishes its step and checkpoints (a lock-free atomic
// store is all a handler may do).
std::atomic<bool> stop_requested{false};
extern "C" void request_stop(int) { stop_requested.store(true); }

// Ctrl-C or a polite kill ends the run at the next step boundary; SA_RESETHAND: a second one
// ends the process at once.
void stop_on_signals() {
  struct sigaction sa {};
  sa.sa_handler = request_stop;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

// The step's loss and its terms that count now (weight > 0), each as its value times its weight,
// so that the terms add up to the loss (with the kernels' weight decay).
std::string progress_line(const TrainProgress& p, const Job* job) {
  std::string terms;
  auto term = [&](const char* name, double value, double weight) {
    if (weight <= 0) return;
    char t[80];
    if (weight == 1)
      std::snprintf(t, sizeof t, "%s %.4f", name, value);
    else
      std::snprintf(t, sizeof t, "%s %.4f x %.3g", name, value, weight);
    terms += (terms.empty() ? "" : ", ") + std::string(t);
  };
  term("kp", p.kp, p.weights.kp);
  term("proj", p.proj, p.weights.proj);
  term("prob", p.prob, p.weights.prob);
  term("find", p.find, p.weights.find);
  char d[300];
  std::snprintf(d, sizeof d, "loss %.4f (%s) lr %.2g, %.0f samples/s%s", p.loss, terms.c_str(), p.lr, p.samples_per_s,
                job ? detail::concat(", exchange ", static_cast<int>(p.exchange_ms + 0.5), " ms").c_str() : "");
  return d;
}

}  // namespace

void add_train_command(CLI::App& app, const GlobalOptions& global) {
  struct Options {
    std::string config;
    std::vector<std::string> data, val, watch;
    std::string out, split;
    bool resume = false, overwrite = false, keep_schedule = false, quiet = false, json = false, no_tune = false,
         sync_bn = false;
    std::int64_t steps = -1, val_every = 0, log_every = 50;
    int batch = 0;
    std::uint64_t seed = 1;
    int threads = 0, val_crops = 0;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = app.add_subcommand("train", "Train a KeyPose model");
  cmd->add_option("--config", o->config, "Training config YAML (reference keys)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--data", o->data, "Training TOD folders (or --split)")->check(CLI::ExistingDirectory);
  cmd->add_option(
         "--split", o->split,
         "A split file (keypose synth corpus writes split.json): trains on its 'train' set (plus any --data) and "
         "validates on its 'val' set unless --val is given")
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out, "Model folder (checkpoints, model.json, train_log.jsonl)")->required();
  cmd->add_option("--val", o->val, "Validation TOD folders (a held-out texture, say)")->check(CLI::ExistingDirectory);
  cmd->add_option("--watch", o->watch,
                  "TOD folders scored at every validation beside it (labelled crops; the real frames, say): logged "
                  "as 'watch' in train_log.jsonl and drawn on the learning curve, never used to choose the checkpoint")
      ->check(CLI::ExistingDirectory);
  cmd->add_flag("--resume", o->resume, "Continue from the checkpoint in --out");
  cmd->add_flag("--overwrite", o->overwrite,
                "Replace the model --out holds (its checkpoint, best/ and log); without it or --resume such a "
                "folder is refused and left as it is");
  cmd->add_option("--steps", o->steps,
                  "Steps (default: the config's); other than the config's, its whole schedule is scaled to them")
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{100000000}));
  cmd->add_flag("--keep-schedule", o->keep_schedule,
                "With --steps: keep the config's schedule as it is, cut at --steps (a first part of a run that "
                "--resume --steps continues exactly)");
  cmd->add_option("--val-every", o->val_every, "Validate and checkpoint every N steps (default: a tenth of the run)");
  cmd->add_option("--val-crops", o->val_crops,
                  "Validate on N jittered crops (dither, rotation) instead of one centroid crop per frame: for "
                  "validation data of a few frames")
      ->check(CLI::Range(0, 1000000));
  cmd->add_option("--batch", o->batch,
                  "Batch size (default: the config's); under mpirun, per rank: the ranks train on batches of "
                  "ranks x batch")
      ->check(CLI::Range(1, 1 << 20));
  cmd->add_flag("--sync-bn", o->sync_bn,
                "Under mpirun: batch norm statistics over the whole batch of all ranks (N ranks at batch b then "
                "compute what one process computes at N x b; a host round trip per batch norm); default: each "
                "rank's own");
  cmd->add_option("--log-every", o->log_every, "Steps between lines of train_log.jsonl")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{100000000}));
  cmd->add_option("--seed", o->seed, "Seed of the initial weights and of every batch");
  cmd->add_option("--threads", o->threads, "Data loader threads (default: one per core)");
  cmd->add_flag("--no-tune", o->no_tune,
                "Skip timing kernel variants for this device (use the defaults and the cache)");
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->add_flag("--json", o->json, "Print the final result as JSON");
  cmd->callback([o, &global] {
    KP_REQUIRE(!o->data.empty() || !o->split.empty(), "train: give the training data with --data or --split");
    Job* job = join_job();  // null unless started by mpirun or srun
    const bool lead = !job || job->rank() == 0;
    const bool quiet = o->quiet || !lead;  // rank 0 reports for all
    LoadedConfig cfg = lead ? read_config(o->config, global) : load_config(o->config, global.lenient);
    if (o->batch > 0) cfg.config.batch_size = o->batch;
    Context ctx(rank_context_options(global.device, job));
    TrainOptions t;
    t.data.assign(o->data.begin(), o->data.end());
    t.val.assign(o->val.begin(), o->val.end());
    t.watch.assign(o->watch.begin(), o->watch.end());
    if (!o->split.empty()) {
      const tod::Split split = tod::read_split(o->split);
      const auto train = tod::split_set(split, "train", o->split);
      t.data.insert(t.data.begin(), train.begin(), train.end());  // --data adds to the split's train set
      if (t.val.empty() && split.sets.count("val") && !split.sets.at("val").empty())
        t.val = tod::split_set(split, "val", o->split);
    }
    t.out = o->out;
    t.resume = o->resume;
    t.overwrite = o->overwrite;
    t.steps = o->steps;
    t.val_every = o->val_every;
    t.seed = o->seed;
    t.threads = o->threads;
    t.tune = !o->no_tune;
    t.log_every = o->log_every;
    t.group = job;
    t.sync_bn = o->sync_bn;
    if (o->val_crops > 0) t.val_crops = {true, o->val_crops, o->seed + 7919};
    Progress progress("train", quiet);
    // --steps other than the config's runs the config's whole schedule in that many steps (a
    // resumed run keeps the schedule its checkpoint stored).
    if (o->steps >= 0 && !o->resume && !o->keep_schedule && o->steps != cfg.config.steps && cfg.config.steps > 0) {
      const TrainConfig scaled = with_steps(cfg.config, o->steps);
      const auto& lr = scaled.learning_rate;
      progress.note(detail::concat("--steps ", o->steps, " of a ", cfg.config.steps,
                                   "-step config: its schedule is scaled by ",
                                   static_cast<double>(o->steps) / cfg.config.steps, " (learning rate ", lr[2],
                                   " to step ", lr[0], ", down to ", lr.back(), " at step ", lr[1], ")"));
      cfg.config = scaled;
    }
    if (!quiet)
      std::fprintf(stderr, "device: %s%s\n", ctx.info().name.c_str(),
                   job ? detail::concat(" (rank 0; ", job->size(), " ranks of batch ", cfg.config.batch_size,
                                        o->sync_bn ? ", batch norm synchronized)" : ")")
                             .c_str()
                       : "");
    if (o->sync_bn && (!job || job->size() == 1))
      progress.note("--sync-bn: one process, nothing to synchronize (it takes effect under mpirun)");
    TrainCallbacks cb;
    cb.message = [&](const std::string& s) { progress.note(s); };
    cb.step = [&](const TrainProgress& p) { progress.update(p.step, p.total, progress_line(p, job), p.eta_s); };
    cb.validation = [&](std::int64_t step, const EvalReport& r) {
      char d[200];
      std::snprintf(d, sizeof d,
                    "validation at step %lld: MAE %.2f mm, <2cm %.1f%%, AUC %.3f, UV %.2f px, disparity %.2f px",
                    static_cast<long long>(step), r.overall.mae_mm, 100 * r.overall.under_2cm, r.overall.auc_10cm,
                    r.overall.uv_px, r.overall.disparity_px);
      progress.note(d);
      plot_learning_curve(fs::path(o->out) / "train_log.jsonl", fs::path(o->out) / "learning_curve.png");
    };
    stop_on_signals();
    t.stop = &stop_requested;
    const TrainResult res = train(ctx, cfg.config, t, cb);
    if (!lead) {  // rank 0 reports; the others end alike
      if (res.interrupted) throw CLI::RuntimeError(130);
      return;
    }
    if (res.interrupted) {
      progress.finish(detail::concat("stopped at step ", res.steps));
      plot_learning_curve(fs::path(o->out) / "train_log.jsonl", fs::path(o->out) / "learning_curve.png");
      std::fprintf(stderr,
                   "train: stopped by a signal after step %lld; the checkpoint in %s holds it. Continue with the "
                   "same command and --resume\n",
                   static_cast<long long>(res.steps), o->out.c_str());
      throw CLI::RuntimeError(130);  // 128 + SIGINT, as a shell reports an interrupted command
    }
    progress.finish(detail::concat("step ", res.steps, ", loss ", res.final_loss));
    if (!cfg.config.model.reads_depth()) {  // the familiarity check (KeyPose's trunk layers) of the last and
                                            // the best checkpoint, on the training frames
      Progress calibrating("calibrate", quiet);
      const tod::Dataset training = tod::read_dataset(t.data);
      int folders = 0;
      for (const fs::path& dir : {fs::path(o->out), fs::path(o->out) / "best"})
        if (fs::exists(checkpoint_file(dir, "model.json"))) {
          calibrate_model_folder(ctx, dir, training, cfg.config.batch_size, calibrating);
          ++folders;
        }
      calibrating.finish(folders == 2 ? "the last and the best checkpoint" : "the checkpoint");
    }
    const fs::path curve = fs::path(o->out) / "learning_curve.png";
    const bool plotted = plot_learning_curve(fs::path(o->out) / "train_log.jsonl", curve);
    if (o->json) {
      nlohmann::json j{{"steps", res.steps}, {"final_loss", res.final_loss}, {"model", o->out}};
      if (res.validation) j["validation"] = report_json(*res.validation);
      if (res.best_step >= 0)
        j["best"] = {
            {"step", res.best_step}, {"mae_mm", res.best_mae_mm}, {"model", (fs::path(o->out) / "best").string()}};
      if (plotted) j["learning_curve"] = curve.string();
      std::printf("%s\n", j.dump(2).c_str());
    } else {
      if (res.validation) print_report(*res.validation, "\nvalidation:");
      std::printf("model: %s (model.safetensors, model.json)\n", o->out.c_str());
      if (res.best_step >= 0)
        std::printf("best validation MAE %.2f mm at step %lld: %s\n", res.best_mae_mm,
                    static_cast<long long>(res.best_step), (fs::path(o->out) / "best").string().c_str());
      if (plotted) std::printf("learning curve: %s\n", curve.string().c_str());
    }
  });
}

}  // namespace kp::app
