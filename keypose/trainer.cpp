#include "keypose/trainer.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <optional>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/file_set.h"
#include "core/folder_lock.h"
#include "keypose/batch_tensors.h"
#include "keypose/checkpoint.h"
#include "keypose/data/targets.h"
#include "keypose/loss.h"
#include "keypose/step_memory.h"

namespace kp {

namespace fs = std::filesystem;

double learning_rate_at(const TrainConfig& c, std::int64_t step) {
  const auto& lr = c.learning_rate;
  const double start = lr[0], end = lr[1];
  const std::size_t m = lr.size() - 3;  // values after lr0
  // lr0 up to `start`, then linear between the values, spaced evenly up to `end`, then the last.
  if (m == 0 || step <= start) return lr[2];
  if (step >= end) return lr.back();
  const double span = (end - start) / static_cast<double>(m);
  const double pos = (static_cast<double>(step) - start) / span;  // 0..m
  const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(pos), m - 1);
  const double f = pos - static_cast<double>(i);
  return lr[2 + i] + f * (lr[3 + i] - lr[2 + i]);
}

float kernel_decay(const TrainConfig& c) { return static_cast<float>(c.model.loss_reg * 1e-3); }

namespace {

int dataset_keypoints(const tod::Dataset& d, const char* what) {
  const int k = d.sequences.front().params.num_kp;
  for (const auto& s : d.sequences)
    KP_REQUIRE(s.params.num_kp == k, what, ": ", s.dir.string(), " has ", s.params.num_kp, " keypoints, ",
               d.sequences.front().dir.string(), " has ", k, "; one model needs one keypoint count");
  return k;
}

// The best checkpoint so far (<out>/best/best.json), if any.
std::optional<std::pair<std::int64_t, double>> read_best(const fs::path& out) {
  std::ifstream in(checkpoint_file(out / "best", "best.json"));
  if (!in) return std::nullopt;
  try {
    const auto j = nlohmann::json::parse(in);
    return std::pair{j.at("step").get<std::int64_t>(), j.at("mae_mm").get<double>()};
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;  // a damaged record: the next validation writes a new one
  }
}

// On resume, the log keeps what led to the checkpoint: lines of later steps (a run killed after
// its last checkpoint logs steps that the resumed run does again) and a line cut by the kill go.
void trim_log(const fs::path& out, std::int64_t step) {
  std::ifstream in(out / "train_log.jsonl");
  if (!in) return;
  std::string kept;
  for (std::string line; std::getline(in, line);) {
    const auto j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_object() && j.contains("step") && j["step"].is_number_integer() && j["step"].get<std::int64_t>() <= step)
      kept += line + "\n";
  }
  in.close();
  write_atomically(out / "train_log.jsonl", [&](std::ostream& f) { f << kept; });
}

void log_line(const fs::path& out, const nlohmann::json& j) {
  std::ofstream f(out / "train_log.jsonl", std::ios::app);
  if (f) f << j.dump() << "\n";
}

// What a training run writes into its folder: a fresh run over these needs --overwrite.
const char* const kModelFiles[] = {"model.json", "model.safetensors", "optimizer.safetensors",
                                   "best",       "train_log.jsonl",   "learning_curve.png"};

// Before anything is written: a folder holding a model is left exactly as it is.
void refuse_existing_model(const fs::path& out) {
  std::string found;
  for (const char* name : kModelFiles)
    if (fs::exists(out / name) || (std::string(name) != "best" && fs::exists(checkpoint_file(out, name))))
      found += (found.empty() ? "" : ", ") + std::string(name);
  if (found.empty()) return;
  std::string at;
  if (fs::exists(checkpoint_file(out, "model.json"))) {
    try {
      at = detail::concat(" (a checkpoint at step ", read_checkpoint_info(out).step, ")");
    } catch (const Error&) {}
  }
  throw Error(detail::concat(out.string(), " already holds a model", at, ": ", found,
                             ". Give --resume to continue it, --overwrite to replace it, or another --out"));
}

void remove_model_files(const fs::path& out) {
  file_set::recover(out);  // an interrupted checkpoint's staged files are the model's too
  for (const char* name : kModelFiles) fs::remove_all(out / name);
}

}  // namespace

TrainResult train(Context& ctx, const TrainConfig& given, const TrainOptions& o, const TrainCallbacks& cb) {
  KP_REQUIRE(!o.data.empty(), "train: no training data given");
  KP_REQUIRE(!o.out.empty(), "train: no output folder given");
  const int ranks = o.group ? o.group->size() : 1;
  const bool lead = !o.group || o.group->rank() == 0;  // the rank that writes and reports
  auto say = [&](const std::string& s) {
    if (cb.message && lead) cb.message(s);
  };
  KP_REQUIRE(!(o.resume && o.overwrite), "train: --resume continues the model in ", o.out.string(),
             ", --overwrite replaces it; give one of them");
  if (lead && !o.resume && !o.overwrite) refuse_existing_model(o.out);
  // A run that fails before writing anything leaves no folder behind (the guard runs after the
  // lock's release, which removes .lock; a folder with anything in it stays).
  struct RemoveIfEmpty {
    fs::path dir;
    ~RemoveIfEmpty() {
      std::error_code ec;
      if (!dir.empty() && fs::is_empty(dir, ec)) fs::remove(dir, ec);
    }
  } created{lead && !fs::exists(o.out) ? o.out : fs::path()};
  std::optional<FolderLock> lock;
  if (lead) lock.emplace(o.out, "keypose train");
  if (lead && o.overwrite) remove_model_files(o.out);
  TrainConfig config = given;
  std::int64_t start = 0;
  std::optional<Checkpoint> resumed;
  if (o.resume) {
    KP_REQUIRE(fs::exists(checkpoint_file(o.out, "model.json")), "train --resume: ", (o.out / "model.json").string(),
               " is missing; there is no checkpoint to resume");
    resumed = read_checkpoint_info(o.out);
    if (to_yaml(resumed->config) != to_yaml(given))
      say("resuming with the config stored in the checkpoint (it differs from the one given)");
    config = resumed->config;
    start = resumed->step;
  }
  const std::int64_t total = o.steps >= 0 ? o.steps : config.steps;
  KP_REQUIRE(start <= total, "train --resume: the checkpoint in ", o.out.string(), " is at step ", start, ", past the ",
             total, " steps asked for; nothing to train (give --steps more than ", start, ")");

  const tod::Dataset data = tod::read_dataset(o.data);
  for (const auto& p : data.problems) say("skipped: " + p);
  const int num_kp = dataset_keypoints(data, "train");
  // Data scored while training (validation, watched): its skipped folders said, its keypoints
  // those of the training data.
  auto read_scored = [&](const std::vector<fs::path>& dirs, const char* what) -> std::optional<tod::Dataset> {
    if (dirs.empty()) return std::nullopt;
    tod::Dataset d = tod::read_dataset(dirs);
    for (const auto& p : d.problems) say(detail::concat("skipped (", what, "): ", p));
    const int k = dataset_keypoints(d, what);
    KP_REQUIRE(k == num_kp, "train: the ", what, " data has ", k, " keypoints, the training data ", num_kp);
    return d;
  };
  const std::optional<tod::Dataset> val = read_scored(o.val, "validation");
  KP_REQUIRE(o.watch.empty() || val, "train: --watch data is scored at each validation; give validation data too");
  const std::optional<tod::Dataset> watch = read_scored(o.watch, "watched");

  const ModelSpec spec = model_spec(config, num_kp);
  const std::unique_ptr<KeypointNetwork> network = make_network(ctx, spec, o.seed);  // one seed, every rank alike
  KeypointNetwork& model = *network;
  Adam adam(model.parameters(kernel_decay(config)), {0.9f, 0.999f, 1e-8f, 5.0f});
  if (resumed) {
    KP_REQUIRE(resumed->spec.num_kp == num_kp, "train --resume: the checkpoint has ", resumed->spec.num_kp,
               " keypoints, the data ", num_kp);
    load_weights(o.out, model);
    load_optimizer(o.out, model, adam);
    say(detail::concat("resumed at step ", start, " of ", total));
  }
  const auto perms = tod::symmetric_permutations(num_kp, config.model.sym);
  // A batch that does not fit the device fails now, with the sizes, not at some later step.
  check_batch_fits(measure_step_memory(ctx, model, spec, config, perms), config.batch_size,
                   ctx.info().device_local_bytes, ctx.info().name);
  if (o.tune) {
    const auto t0 = std::chrono::steady_clock::now();
    // A model shape this device has not seen takes minutes to time: say so while it runs.
    bool told = false;
    auto tell = [&](const char* what) {
      return [&, what](int done, int layers, int tuned) {
        if (tuned > 0 && (!told || done == layers))
          say(detail::concat("timing kernel variants for this device (", what,
                             ", new shapes; once, then cached): ", done, " of ", layers, " layers"));
        told = told || tuned > 0;
      };
    };
    const int tuned = model.tune(ctx, config.batch_size, true, tell("training")) +
                      (val ? model.tune(ctx, config.batch_size, false, tell("validation")) : 0);
    if (tuned > 0)
      say(detail::concat("tuned ", tuned, " kernel shape(s) for this device in ",
                         std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), " s (cached)"));
  }

  tod::LoaderOptions lo;
  lo.batch_size = config.batch_size;
  lo.seed = o.seed;
  lo.threads = o.threads;
  lo.first_batch = static_cast<std::uint64_t>(start);
  lo.shards = ranks;
  lo.shard = o.group ? o.group->rank() : 0;
  lo.masks = true;  // when the config trains towards them
  tod::Loader loader(data, config, lo);
  std::optional<GradientAverager> averager;
  if (ranks > 1) averager.emplace(*o.group, adam.params());
  // Only now: the memory measurement and the tuning above run alone on each rank.
  if (o.sync_bn && ranks > 1) model.sync_batch_norm(o.group);

  const std::int64_t val_every = o.val_every > 0 ? o.val_every : std::max<std::int64_t>(1, total / 10);
  const std::int64_t ckpt_every = o.checkpoint_every > 0 ? o.checkpoint_every : val_every;
  TrainResult result;
  result.steps = start;
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  double window_start_s = 0;
  std::int64_t window_steps = 0;
  double rate = 0;
  std::int64_t last_saved = resumed ? start : -1;  // the last checkpoint written, for a divergence message
  auto save = [&](std::int64_t step) {
    if (lead) save_checkpoint(o.out, model, &adam, {step, config, spec});
    last_saved = step;
  };
  if (const auto best = o.resume ? read_best(o.out) : std::nullopt)
    std::tie(result.best_step, result.best_mae_mm) = *best;
  // A fresh run starts in a folder without a log or best/ (refused, or cleared by --overwrite,
  // above); a resumed one keeps the log up to its checkpoint.
  if (lead && o.resume) trim_log(o.out, start);
  if (val && !resumed && lead) {
    const EvalReport base = evaluate_mean_baseline(data, *val, config, num_kp, o.val_crops);
    log_line(o.out, {{"step", 0}, {"baseline", report_json(base)}});
    if (watch)
      log_line(o.out,
               {{"step", 0}, {"watch_baseline", report_json(evaluate_mean_baseline(data, *watch, config, num_kp))}});
  }
  auto validate = [&](std::int64_t step) {
    if (!val || !lead) return;
    EvalReport r = evaluate(ctx, model, *val, config, config.batch_size, {}, o.val_crops);
    log_line(o.out, {{"step", step}, {"validation", report_json(r)}});
    if (watch)
      log_line(o.out,
               {{"step", step}, {"watch", report_json(evaluate(ctx, model, *watch, config, config.batch_size))}});
    if (cb.validation) cb.validation(step, r);
    if (result.best_step < 0 || r.overall.mae_mm < result.best_mae_mm) {
      result.best_step = step;
      result.best_mae_mm = r.overall.mae_mm;
      // Weights only (no optimizer state): the best model is for evaluating, not for resuming.
      // Its numbers (best.json) are saved in the same unit as its weights.
      const std::string text = nlohmann::json{{"step", step},
                                              {"mae_mm", r.overall.mae_mm},
                                              {"uv_px", r.overall.uv_px},
                                              {"disparity_px", r.overall.disparity_px}}
                                   .dump(2) +
                               "\n";
      save_checkpoint(o.out / "best", model, nullptr, {step, config, spec}, {{"best.json", text}});
    }
    result.validation = std::move(r);
  };

  // Whatever ends the run early (a diverged loss, a lost GPU, no memory) says where it can go on.
  try {
    for (std::int64_t step = start; step < total; ++step) {
      const tod::HostBatch batch = *loader.next();
      if (step == 0) {  // a fresh run starts its output biases at the first batch's mean target
        std::vector<double> sum;
        std::size_t count = 0;
        accumulate_targets(batch, spec.crop_width, spec.crop_height, sum, count);
        if (ranks > 1) {  // the mean over the whole batch of all ranks
          std::vector<float> all(sum.begin(), sum.end());
          all.push_back(static_cast<float>(count));
          o.group->allreduce_sum(all);
          for (std::size_t i = 0; i < sum.size(); ++i) sum[i] = all[i];
          count = static_cast<std::size_t>(all.back());
        }
        std::vector<float> mean;
        for (double v : sum) mean.push_back(static_cast<float>(v / static_cast<double>(count)));
        model.init_output_bias(mean);
      }
      Tape tape;
      const BatchTensors t = upload_batch(ctx, batch);
      const LossTargets targets = loss_targets(ctx, batch, spec, perms, config.model.loss_disparity);
      const auto out = model.forward(tape, t.input(), true);
      LossWeights weights = loss_weights(config.model, step);
      const Loss loss = keypose_loss(tape, out, targets, weights);
      if (!loss.prob) weights.prob = 0;  // the regression head has no locality term
      tape.backward(loss.total);
      if (averager) averager->average();  // a second submit: the ranks exchange gradients
      const double lr = learning_rate_at(config, step);
      adam.step(static_cast<float>(lr));
      // The step's (last) submit; with ranks, the means over all of them.
      std::vector<Tensor> terms{loss.total->value, loss.per_sample->value, loss.kp->value, loss.proj->value};
      if (loss.prob) terms.push_back(loss.prob->value);
      if (loss.find) terms.push_back(loss.find->value);
      const auto got = Tensor::download_all(terms);  // one submit, also where memory is not mapped
      const LossTerms at_best =
          terms_at_best_order(targets.perms, got[1], got[2], got[3], loss.prob ? got[4] : std::vector<float>{},
                              loss.find ? got.back() : std::vector<float>{});
      std::vector<float> losses{got[0][0], static_cast<float>(at_best.kp), static_cast<float>(at_best.proj),
                                static_cast<float>(at_best.prob), static_cast<float>(at_best.find)};
      if (ranks > 1) {
        o.group->allreduce_sum(losses);
        for (float& v : losses) v /= static_cast<float>(ranks);
      }
      const float value = losses[0];
      if (!std::isfinite(value))
        throw Error(detail::concat("training diverged at step ", step + 1, ": the loss is ", value, " (keypoints ",
                                   losses[1], ", projection ", losses[2], ", locality ", losses[3], "; learning rate ",
                                   lr, "); lower the learning rate or check the data"));
      result.final_loss = value;
      result.steps = step + 1;

      const double now = std::chrono::duration<double>(clock::now() - t0).count();
      ++window_steps;
      if (now - window_start_s >= 2.0 || step + 1 == total || window_steps == 1) {
        rate = window_steps * config.batch_size * ranks / std::max(1e-9, now - window_start_s);
        window_start_s = now;
        window_steps = 0;
      }
      TrainProgress p;
      p.step = step + 1;
      p.total = total;
      p.loss = value;
      p.kp = losses[1];
      p.proj = losses[2];
      p.prob = losses[3];
      p.find = losses[4];
      p.lr = lr;
      p.weights = weights;
      p.samples_per_s = rate;
      // The run's own pace, validations and checkpoints included: a window's rate alone jumped
      // after each validation (the ETA once read 7 minutes where 1.5 remained).
      p.eta_s = now / static_cast<double>(step + 1 - start) * static_cast<double>(total - step - 1);
      p.exchange_ms = averager ? averager->last_exchange_ms() : 0;
      if (cb.step && lead) cb.step(p);
      if (lead && ((step + 1) % std::max<std::int64_t>(1, o.log_every) == 0 || step + 1 == total))
        log_line(o.out, [&] {
          nlohmann::json j{{"step", p.step}, {"loss", p.loss}, {"kp", p.kp},           {"proj", p.proj},
                           {"prob", p.prob}, {"lr", lr},       {"samples_per_s", rate}};
          if (loss.find) j["find"] = p.find;
          return j;
        }());
      const bool last = step + 1 == total;
      bool stopping = !last && o.stop && o.stop->load();
      if (ranks > 1) {  // any rank's request stops all at this step
        float vote[1] = {stopping ? 1.0f : 0.0f};
        o.group->allreduce_sum(vote);
        stopping = vote[0] > 0;
      }
      if ((step + 1) % val_every == 0 || last) validate(step + 1);
      if ((step + 1) % ckpt_every == 0 || last || stopping) save(step + 1);
      if ((step + 1) % val_every == 0 || (step + 1) % ckpt_every == 0) {  // samples/s counts training alone
        window_start_s = std::chrono::duration<double>(clock::now() - t0).count();
        window_steps = 0;
      }
      if (stopping) {
        result.interrupted = true;
        break;
      }
    }
  } catch (const Error& e) {
    throw Error(detail::concat(e.what(), ". ",
                               last_saved >= 0 ? detail::concat("The last checkpoint written is step ", last_saved,
                                                                " in ", o.out.string(), " (--resume continues from it)")
                                               : std::string("No checkpoint was written yet")));
  }
  if (start >= total) {  // nothing left to train: still report and keep a checkpoint
    validate(start);
    if (!resumed) save(start);
  }
  return result;
}

}  // namespace kp
