// keypose bench model: the full KeyPose network on the device: inference ms per sample (fused
// path), training samples per second, peak device memory, a per-layer breakdown against the FMA
// peak measured in the same run.
#include <algorithm>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <random>

#include "apps/commands.h"
#include "engine/ops/conv2d.h"
#include "engine/peak.h"
#include "keypose/model.h"

namespace kp::app {

namespace {

struct BenchModelOptions {
  int channels = 48, batch = 1, reps = 5;
  bool train = false, integral = false, no_tune = false, json = false;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void run_bench_model(const BenchModelOptions& o, const GlobalOptions& g) {
  Context ctx({g.device});
  TrainConfig cfg;
  cfg.model.num_filters = o.channels;
  cfg.model.use_regress = !o.integral;
  const ModelSpec spec = model_spec(cfg, 2);
  KeyPoseModel model(ctx, spec, 1);
  const int tuned = o.no_tune ? 0 : model.tune(ctx, o.batch, o.train);
  ctx.tuning().set_enabled(!o.no_tune);
  const PeakResult peak = measure_fma_peak(ctx);
  std::mt19937 rng(3);
  std::normal_distribution<float> nd;
  std::vector<float> img(static_cast<std::size_t>(o.batch) * 6 * spec.crop_height * spec.crop_width);
  for (auto& v : img) v = nd(rng);
  Var x = make_var(Tensor::from(ctx, {o.batch, 6, spec.crop_height, spec.crop_width}, img));

  // Inference (fused), timed without per-dispatch barriers.
  auto infer = [&] {
    Tape tape;
    tape.set_enabled(false);
    model.forward(tape, x, false).uvd->value.download();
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
  for (const auto& r : model.summary(o.batch))
    if (r.trainable > 0)
      for (const auto& [name, t] : state)
        if (name == r.name + ".conv.weight")
          layer_gflop[r.name] = ops::conv2d_flops({o.batch, t.dim(1), spec.crop_height, spec.crop_width}, t.shape()) * 1e-9;

  double train_sps = 0, train_peak_mib = 0, train_ms = 0;
  if (o.train) {
    Adam adam(model.parameters(1e-5f), {0.9f, 0.999f, 1e-8f, 5.0f});
    auto step = [&] {
      Tape tape;
      Var loss = fn::sum_squares(tape, model.forward(tape, x, true).uvd);
      tape.backward(loss);
      adam.step(1e-4f);
      loss->value.download();
      return ctx.stream().last_submit_ms();
    };
    step();
    ctx.reset_peak_memory();
    std::vector<double> st;
    for (int r = 0; r < std::max(2, o.reps / 2); ++r) st.push_back(step());
    train_ms = median(st);
    train_sps = o.batch / (train_ms * 1e-3);
    train_peak_mib = ctx.memory_stats().peak / 1048576.0;
  }

  double gflop = 0;
  for (const auto& [l, gf] : layer_gflop) gflop += gf;
  if (o.json) {
    nlohmann::json j{{"device", ctx.info().name},
                     {"channels", o.channels},
                     {"head", o.integral ? "integral" : "regression"},
                     {"batch", o.batch},
                     {"fma_peak_gflops", peak.gflops},
                     {"shapes_tuned", tuned},
                     {"inference_ms_per_sample", infer_ms / o.batch},
                     {"inference_gflops", gflop / (infer_ms * 1e-3)},
                     {"inference_peak_mib", infer_peak_mib}};
    for (const auto& l : order)
      j["layers"].push_back({{"layer", l}, {"ms", layer_ms[l]}, {"gflop", layer_gflop.count(l) ? layer_gflop[l] : 0.0}});
    if (o.train) {
      j["train_samples_per_s"] = train_sps;
      j["train_ms_per_step"] = train_ms;
      j["train_peak_mib"] = train_peak_mib;
    }
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf("device: %s; FMA peak %.1f GFLOP/s; %d shape(s) newly tuned\n", ctx.info().name.c_str(), peak.gflops, tuned);
  std::printf("KeyPose %d channels, %s head, batch %d: %.2f GFLOP per sample\n\n", o.channels,
              o.integral ? "integral" : "regression", o.batch, gflop / o.batch);
  std::printf("inference (fused): %.2f ms per sample (%.1f ms per batch), %.1f GFLOP/s = %.0f%% of peak, peak memory %.0f MiB\n",
              infer_ms / o.batch, infer_ms, gflop / (infer_ms * 1e-3), 100 * gflop / (infer_ms * 1e-3) / peak.gflops,
              infer_peak_mib);
  if (o.train)
    std::printf("training: %.1f samples/s (%.1f ms per step of %d), peak memory %.0f MiB\n", train_sps, train_ms, o.batch,
                train_peak_mib);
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
}

}  // namespace

void add_bench_model_command(CLI::App& bench, const GlobalOptions& global) {
  auto o = std::make_shared<BenchModelOptions>();
  auto* cmd = bench.add_subcommand("model", "The full KeyPose network: inference ms/sample, training samples/s, memory");
  cmd->add_option("--channels", o->channels, "Trunk channels (48 instance, 64 category)")->check(CLI::Range(1, 512));
  cmd->add_option("--batch", o->batch, "Batch size")->check(CLI::Range(1, 1024));
  cmd->add_option("--reps", o->reps, "Timed repetitions (median reported)")->check(CLI::Range(1, 1000));
  cmd->add_flag("--train", o->train, "Also time training steps (forward, backward, Adam)");
  cmd->add_flag("--integral", o->integral, "The integral head instead of the regression head");
  cmd->add_flag("--no-tune", o->no_tune, "Use the default kernel variants (no autotuning)");
  cmd->add_flag("--json", o->json, "Print JSON");
  cmd->callback([o, &global] { run_bench_model(*o, global); });
}

}  // namespace kp::app
