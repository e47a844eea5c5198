// keypose bench model: the full KeyPose network on the device: inference ms per sample (fused
// path), training samples per second, peak device memory, a per-layer breakdown against the FMA
// peak measured in the same run. Under mpirun, the training steps run data-parallel: each rank
// reports its samples/s, rank 0 prints them with the total and the time of the gradient exchange.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>

#include "apps/commands.h"
#include "apps/config_file.h"
#include "apps/mpi_job.h"
#include "core/order_statistics.h"
#include "engine/ops/conv2d.h"
#include "engine/peak.h"
#include "keypose/densefusion.h"
#include "keypose/model.h"

namespace kp::app {

namespace {

struct BenchModelOptions {
  int channels = 48, batch = 1, reps = 5;
  bool batch_given = false;
  std::string config;  // take the model (and batch) from a training config instead
  bool train = false, integral = false, no_tune = false, json = false, profile = false, sync_bn = false;
};

struct StepProfileRow {
  std::string family;
  int dispatches = 0;
  double ms = 0;
};

// Per-command device times grouped by op family (the label after its scopes) or by layer (the
// first scope; "(other)" outside any), largest first.
std::vector<StepProfileRow> profile_by(const std::vector<DispatchTime>& times, bool by_layer) {
  std::map<std::string, StepProfileRow> rows;
  for (const auto& t : times) {
    const auto slash = by_layer ? t.label.find('/') : t.label.rfind('/');
    const std::string family = slash == std::string::npos ? (by_layer ? "(other)" : t.label)
                               : by_layer                 ? t.label.substr(0, slash)
                                                          : t.label.substr(slash + 1);
    auto& r = rows[family];
    r.family = family;
    ++r.dispatches;
    r.ms += t.ms;
  }
  std::vector<StepProfileRow> out;
  for (auto& [k, r] : rows) out.push_back(r);
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.ms > b.ms; });
  return out;
}

// A batch of n samples' depth points for the RGB-D baseline: the shapes and a plausible geometry
// are all its timing depends on.
tod::HostBatch random_point_batch(int n, const ModelSpec& spec, std::mt19937& rng) {
  tod::HostBatch b;
  b.size = n;
  b.num_kp = spec.num_kp;
  b.width = spec.crop_width;
  b.height = spec.crop_height;
  b.num_points = spec.num_points;
  std::uniform_real_distribution<float> side(-0.1f, 0.1f), depth(0.5f, 1.0f);
  std::uniform_int_distribution<int> pixel(0, spec.crop_width * spec.crop_height - 1);
  const Eigen::Matrix4d q = tod::CameraModel{200, 200, 48, 40, 0.12, spec.crop_width, spec.crop_height}.Q();
  for (int s = 0; s < n; ++s) {
    std::vector<Eigen::Vector3f> points;
    std::vector<int> pixels;
    for (int i = 0; i < spec.num_points; ++i) {
      points.emplace_back(side(rng), side(rng), depth(rng));
      pixels.push_back(pixel(rng));
    }
    tod::append_points(b, points, pixels);
    for (int i = 0; i < 16; ++i) b.crop_to_camera.push_back(static_cast<float>(q(i / 4, i % 4)));
  }
  return b;
}

void run_bench_model(const BenchModelOptions& o, const GlobalOptions& g) {
  Job* job = o.train ? join_job() : nullptr;  // data-parallel training steps under mpirun
  const int ranks = job ? job->size() : 1;
  Context ctx(rank_context_options(g.device, job));
  TrainConfig cfg;
  if (!o.config.empty()) {
    cfg = read_config(o.config, g).config;
  } else {
    cfg.model.num_filters = o.channels;
    cfg.model.use_regress = !o.integral;
  }
  const ModelSpec spec = model_spec(cfg, 2);
  const int batch = o.config.empty() || o.batch_given ? o.batch : cfg.batch_size;
  const int channels = spec.channels;
  const bool integral = !spec.regression;
  const std::unique_ptr<KeypointNetwork> network = make_network(ctx, spec, 1);
  KeypointNetwork& model = *network;
  const int tuned = o.no_tune ? 0 : model.tune(ctx, batch, o.train);
  ctx.tuning().set_enabled(!o.no_tune);
  const PeakResult peak = measure_fma_peak(ctx);
  std::mt19937 rng(3);
  std::normal_distribution<float> nd;
  std::vector<float> img(static_cast<std::size_t>(batch) * 6 * spec.crop_height * spec.crop_width);
  for (auto& v : img) v = nd(rng);
  Var x = make_var(Tensor::from(ctx, {batch, 6, spec.crop_height, spec.crop_width}, img));
  // The RGB-D baseline's: random points 0.5-1 m in front, at random pixels.
  const std::optional<PointInputs> points =
      spec.densefusion ? std::optional(upload_points(ctx, random_point_batch(batch, spec, rng))) : std::nullopt;
  const NetworkInput input = network_input(x, points);

  // Inference (fused), timed without per-dispatch barriers.
  auto infer = [&] {
    Tape tape;
    tape.set_enabled(false);
    model.forward(tape, input, false).uvd->value.download();
    return ctx.stream().last_submit_ms();
  };
  infer();
  ctx.reset_peak_memory();
  std::vector<double> times;
  for (int r = 0; r < o.reps; ++r) times.push_back(infer());
  const double infer_ms = median(times);
  const double infer_peak_mib = ctx.memory_stats().peak / 1048576.0;

  // Per-layer device time of one profiled inference.
  ctx.stream().set_profiling(true);
  infer();
  std::map<std::string, double> layer_ms;
  std::vector<std::string> order;
  double total_profiled = 0;
  for (const auto& t : ctx.stream().last_profile()) {
    const std::string layer = t.label.find('/') == std::string::npos ? "(other)" : t.label.substr(0, t.label.find('/'));
    if (!layer_ms.count(layer)) order.push_back(layer);
    layer_ms[layer] += t.ms;
    total_profiled += t.ms;
  }
  ctx.stream().set_profiling(false);
  std::map<std::string, double> layer_gflop;
  const auto state = model.state();
  for (const auto& r : model.summary(batch))  // each layer at its output's size (a crop's map or a point set)
    if (r.trainable > 0)
      for (const auto& [name, t] : state)
        if (name == r.name + ".conv.weight")
          layer_gflop[r.name] = ops::conv2d_flops({batch, t.dim(1), r.output[2], r.output[3]}, t.shape()) * 1e-9;

  double train_sps = 0, train_peak_mib = 0, train_ms = 0, train_host_ms = 0;
  double total_sps = 0, exchange_ms = 0, reduce_ms = 0, wait_ms = 0;  // data-parallel: all ranks; per step
  std::int64_t gradient_floats = 0;
  std::vector<double> rank_sps;
  std::vector<StepProfileRow> train_profile, train_layers;
  if (o.train) {
    Adam adam(model.parameters(1e-5f), {0.9f, 0.999f, 1e-8f, 5.0f});
    if (o.sync_bn && ranks > 1) model.sync_batch_norm(job);
    std::optional<GradientAverager> averager;
    if (ranks > 1) averager.emplace(*job, adam.params());
    std::vector<double> exchange, reduce, wait;
    // Returns {wall ms of the whole step, ms of its submit}: the difference is host recording time.
    auto step = [&] {
      const auto t0 = std::chrono::steady_clock::now();
      Tape tape;
      Var loss = fn::sum_squares(tape, model.forward(tape, input, true).uvd);
      tape.backward(loss);
      if (averager) {
        averager->average();
        exchange.push_back(averager->last_exchange_ms());
        reduce.push_back(averager->last_reduce_ms());
        wait.push_back(averager->last_wait_ms());
      }
      adam.step(1e-4f);
      loss->value.download();
      const double wall = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      return std::pair{wall, ctx.stream().last_submit_ms()};
    };
    step();
    exchange.clear();
    reduce.clear();
    wait.clear();
    ctx.reset_peak_memory();
    std::vector<double> st, host;
    for (int r = 0; r < std::max(2, o.reps / 2); ++r) {
      const auto [wall, submit] = step();
      st.push_back(wall);
      host.push_back(wall - submit);
    }
    train_ms = median(st);
    train_host_ms = median(host);
    train_sps = batch / (train_ms * 1e-3);
    train_peak_mib = ctx.memory_stats().peak / 1048576.0;
    total_sps = train_sps;
    if (averager) {
      gradient_floats = averager->floats();
      exchange_ms = median(exchange);
      reduce_ms = median(reduce);
      wait_ms = median(wait);
      std::vector<float> each(static_cast<std::size_t>(ranks), 0.0f);  // every rank's samples/s, gathered
      each[static_cast<std::size_t>(job->rank())] = static_cast<float>(train_sps);
      job->allreduce_sum(each);
      rank_sps.assign(each.begin(), each.end());
      total_sps = 0;
      for (double v : rank_sps) total_sps += v;
    }
    if (o.profile) {
      ctx.stream().set_profiling(true);
      step();
      train_profile = profile_by(ctx.stream().last_profile(), false);
      train_layers = profile_by(ctx.stream().last_profile(), true);
      ctx.stream().set_profiling(false);
    }
  }

  double gflop = 0;
  for (const auto& [l, gf] : layer_gflop) gflop += gf;
  if (job && job->rank() != 0) return;  // rank 0 reports for all
  if (o.json) {
    nlohmann::json j{{"device", ctx.info().name},
                     {"network", network_name(spec)},
                     {"channels", channels},
                     {"head", integral ? "integral" : "regression"},
                     {"batch", batch},
                     {"fma_peak_gflops", peak.gflops},
                     {"shapes_tuned", tuned},
                     {"inference_ms_per_sample", infer_ms / batch},
                     {"inference_gflops", gflop / (infer_ms * 1e-3)},
                     {"inference_peak_mib", infer_peak_mib}};
    for (const auto& l : order)
      j["layers"].push_back(
          {{"layer", l}, {"ms", layer_ms[l]}, {"gflop", layer_gflop.count(l) ? layer_gflop[l] : 0.0}});
    if (o.train) {
      j["train_samples_per_s"] = train_sps;
      j["train_ms_per_step"] = train_ms;
      j["train_host_ms_per_step"] = train_host_ms;
      j["train_peak_mib"] = train_peak_mib;
      if (job) {
        j["ranks"] = ranks;
        j["sync_bn"] = o.sync_bn;
        j["train_samples_per_s_per_rank"] = rank_sps;
        j["train_samples_per_s_total"] = total_sps;
        j["gradient_floats"] = gradient_floats;
        j["exchange_ms_per_step"] = exchange_ms;
        j["reduce_ms_per_step"] = reduce_ms;
        j["wait_ms_per_step"] = wait_ms;
      }
      for (const auto& r : train_profile)
        j["train_profile"].push_back({{"family", r.family}, {"dispatches", r.dispatches}, {"ms", r.ms}});
      for (const auto& r : train_layers)
        j["train_layers"].push_back({{"layer", r.family}, {"dispatches", r.dispatches}, {"ms", r.ms}});
    }
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf("device: %s; FMA peak %.1f GFLOP/s; %d shape(s) newly tuned\n", ctx.info().name.c_str(), peak.gflops,
              tuned);
  if (spec.densefusion)
    std::printf(
        "DenseFusion (the RGB-D baseline): %d-channel colour trunk, %d points, global feature %d, batch %d: "
        "%.2f GFLOP per sample\n\n",
        channels, spec.num_points, spec.global_features, batch, gflop / batch);
  else
    std::printf("KeyPose %d channels, %s head, batch %d: %.2f GFLOP per sample\n\n", channels,
                integral ? "integral" : "regression", batch, gflop / batch);
  std::printf(
      "inference (fused): %.2f ms per sample (%.1f ms per batch), %.1f GFLOP/s = %.0f%% of peak, peak memory %.0f "
      "MiB\n",
      infer_ms / batch, infer_ms, gflop / (infer_ms * 1e-3), 100 * gflop / (infer_ms * 1e-3) / peak.gflops,
      infer_peak_mib);
  if (o.train)
    std::printf("training: %.1f samples/s (%.1f ms per step of %d), peak memory %.0f MiB\n", train_sps, train_ms, batch,
                train_peak_mib);
  if (job) {
    std::printf("data-parallel: %d ranks%s, samples/s per rank:", ranks, o.sync_bn ? " (batch norm synchronized)" : "");
    for (double v : rank_sps) std::printf(" %.1f", v);
    std::printf("; total %.1f\n", total_sps);
    std::printf(
        "gradient exchange per step (%lld floats): %.2f ms: waiting for the slowest rank %.2f ms, MPI_Allreduce %.2f "
        "ms, the rest transfers\n",
        static_cast<long long>(gradient_floats), exchange_ms, wait_ms, reduce_ms);
  }
  std::printf("\n%-22s %10s %8s %10s %8s\n", "layer (profiled run)", "ms", "GFLOP", "GFLOP/s", "% peak");
  for (const auto& l : order) {
    const double gf = layer_gflop.count(l) ? layer_gflop[l] : 0;
    if (gf > 0)
      std::printf("%-22s %10.3f %8.3f %10.1f %7.1f%%\n", l.c_str(), layer_ms[l], gf, gf / (layer_ms[l] * 1e-3),
                  100 * gf / (layer_ms[l] * 1e-3) / peak.gflops);
    else
      std::printf("%-22s %10.3f %8s %10s %8s\n", l.c_str(), layer_ms[l], "-", "-", "-");
  }
  std::printf("%-22s %10.3f\n", "total", total_profiled);
  if (train_profile.empty()) return;
  // Profiled commands each wait for the one before, so their sum exceeds the unprofiled step.
  double sum = 0;
  int count = 0;
  for (const auto& r : train_profile) sum += r.ms, count += r.dispatches;
  std::printf("\n%-28s %10s %10s %8s\n", "training step, by op family", "commands", "ms", "share");
  for (const auto& r : train_profile)
    std::printf("%-28s %10d %10.2f %7.1f%%\n", r.family.c_str(), r.dispatches, r.ms, 100 * r.ms / sum);
  std::printf("%-28s %10d %10.2f (serialised; the unprofiled step: %.1f ms device, %.1f ms host)\n", "total", count,
              sum, train_ms - train_host_ms, train_host_ms);
  std::printf("\n%-28s %10s %10s %8s\n", "training step, by layer", "commands", "ms", "share");
  for (const auto& r : train_layers)
    std::printf("%-28s %10d %10.2f %7.1f%%\n", r.family.c_str(), r.dispatches, r.ms, 100 * r.ms / sum);
}

}  // namespace

void add_bench_model_command(CLI::App& bench, const GlobalOptions& global) {
  auto o = std::make_shared<BenchModelOptions>();
  auto* cmd =
      bench.add_subcommand("model", "The full KeyPose network: inference ms/sample, training samples/s, memory");
  cmd->add_option("--channels", o->channels, "Trunk channels (48 instance, 64 category)")->check(CLI::Range(1, 512));
  cmd->add_option("--batch", o->batch, "Batch size")->check(CLI::Range(1, 1024));
  cmd->add_option("--reps", o->reps, "Timed repetitions (median reported)")->check(CLI::Range(1, 1000));
  cmd->add_flag("--train", o->train, "Also time training steps (forward, backward, Adam)");
  cmd->add_flag("--integral", o->integral, "The integral head instead of the regression head");
  cmd->add_flag("--no-tune", o->no_tune, "Use the default kernel variants (no autotuning)");
  cmd->add_option("--config", o->config,
                  "Take the model and batch from a training config (e.g. configs/small_cpu.yaml)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--profile", o->profile, "With --train: device time of one training step per op family");
  cmd->add_flag("--sync-bn", o->sync_bn, "With --train under mpirun: synchronized batch norm");
  cmd->add_flag("--json", o->json, "Print JSON");
  cmd->callback([o, &global, cmd] {
    o->batch_given = cmd->count("--batch") > 0;
    run_bench_model(*o, global);
  });
}

}  // namespace kp::app
