// The training loop: batches from the loader, forward, the KeyPose loss, backward and Adam, one
// submit per step; validation and checkpoints every so many steps. Everything comes from the
// reference config keys: batch_size, steps, learning_rate (schedule), the loss weights and
// ramps, loss_reg (weight decay = loss_reg * 1e-3 on conv kernels: 1e-5 for the reference's
// 0.01). Adam: beta 0.9 / 0.999, epsilon 1e-8, each gradient tensor clipped to norm 5.
// A batch depends only on (seed, step), so a resumed run continues exactly as an unbroken one.
// Under mpirun (TrainOptions::group) the ranks train data-parallel: one batch split among them,
// gradients averaged before each Adam step (engine/collective.h).
// With validation data the run also keeps the checkpoint of the best validation MAE in
// <out>/best/ (best.json says which step), and logs the predict-the-mean baseline on the
// validation data once, so the learning curve can show the line a model must get under; watched
// data (real frames, say) is scored beside it at every validation and never picks a checkpoint.
#pragma once

#include <atomic>

#include <filesystem>
#include <functional>
#include <optional>

#include "engine/collective.h"
#include "keypose/evaluate.h"
#include "keypose/loss.h"
#include "keypose/model.h"

namespace kp {

double learning_rate_at(const TrainConfig& config, std::int64_t step);
float kernel_decay(const TrainConfig& config);

struct TrainOptions {
  std::vector<std::filesystem::path> data, val;
  // Data evaluated beside validation at every validation step (labelled crops), logged as
  // "watch" with its own predict-the-mean baseline ("watch_baseline", at step 0) and drawn on the
  // learning curve; it never chooses the checkpoint (real frames the model must not be fitted to).
  std::vector<std::filesystem::path> watch;
  std::filesystem::path out;
  bool resume = false;
  // A folder that already holds a model (a checkpoint, best/ or a training log) is refused unless
  // the run resumes it or `overwrite` says to replace it: a fresh run never deletes a trained
  // model without being asked.
  bool overwrite = false;
  std::int64_t steps = -1;            // -1: the config's
  std::int64_t val_every = 0;         // 0: a tenth of the steps
  std::int64_t checkpoint_every = 0;  // 0: with every validation (and at the end)
  std::uint64_t seed = 1;
  int threads = 0;      // loader threads; 0: one per core
  EvalCrops val_crops;  // default: the paper's centroid crops of every val frame
  bool tune = true;     // time kernel variants for this device first (cached)
  // When it becomes true (a signal handler's flag): the running step finishes, its checkpoint is
  // written, and train returns with `interrupted` set. --resume continues from it exactly.
  const std::atomic<bool>* stop = nullptr;
  std::int64_t log_every = 50;  // steps between lines of train_log.jsonl (and the last step)
  // Data-parallel training (keypose train under mpirun): this process is one rank of `group`.
  // Each rank trains on its shard of every batch (the config's batch_size per rank: the ranks
  // together train on batches of size x batch_size, the samples one process would draw at that
  // batch size), the gradients are averaged over the ranks before every Adam step, and rank 0
  // alone validates and writes the checkpoints, the log and the callbacks. With sync_bn the batch
  // norms use the statistics of the whole batch; without, each rank's own (rank 0's running
  // statistics are the ones saved).
  Collective* group = nullptr;
  bool sync_bn = false;
};

struct TrainProgress {
  std::int64_t step = 0, total = 0;                               // step just done (1-based count) of total
  double loss = 0, kp = 0, proj = 0, prob = 0, find = 0, lr = 0;  // find: the finder's term
  LossWeights weights;       // of the three terms at this step (0: not part of the loss now)
  double samples_per_s = 0;  // all ranks together, over the last seconds of training (validation excluded)
  double eta_s = 0;          // the rest at this run's average pace so far, validations included
  double exchange_ms = 0;    // data-parallel: this step's gradient exchange
};

struct TrainCallbacks {
  std::function<void(const TrainProgress&)> step;
  std::function<void(std::int64_t step, const EvalReport&)> validation;
  std::function<void(const std::string&)> message;
};

struct TrainResult {
  std::int64_t steps = 0;
  double final_loss = 0;
  std::optional<EvalReport> validation;
  std::int64_t best_step = -1;  // the step of <out>/best/, -1 without validation
  double best_mae_mm = 0;
  bool interrupted = false;  // stopped early by TrainOptions::stop, checkpointed at `steps`
};

TrainResult train(Context& ctx, const TrainConfig& config, const TrainOptions& options, const TrainCallbacks& cb = {});

}  // namespace kp
