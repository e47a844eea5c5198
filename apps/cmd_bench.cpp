// keypose bench ops: device time of the engine's kernels on the reference layer (64 -> 64
// channels, 180x120, dilation 4, batch 1), as GFLOP/s and as a share of the device's FMA peak
// measured in the same run.
#include <algorithm>
#include <cstdio>
#include <functional>
#include <nlohmann/json.hpp>
#include <random>

#include "apps/commands.h"
#include "engine/context.h"
#include "engine/ops/batchnorm.h"
#include "engine/ops/conv2d.h"
#include "engine/ops/pointwise.h"
#include "engine/ops/spatial.h"
#include "engine/peak.h"

namespace kp::app {

namespace {

struct BenchOpsOptions {
  bool json = false;
  int reps = 5;
  std::int64_t channels = 64, height = 120, width = 180, batch = 1;
  int dilation = 4;
  ops::ConvForwardConfig fwd;
  ops::ConvWeightConfig wgt;
};

struct Row {
  std::string name;
  double ms = 0;     // median device time of the op's kernels
  double gflop = 0;  // work per run (0: not a FLOP-bound op)
};

Tensor random_tensor(Context& ctx, const Shape& s, std::mt19937& rng) {
  std::normal_distribution<float> d(0.0f, 1.0f);
  std::vector<float> v(static_cast<std::size_t>(s.numel()));
  for (auto& x : v) x = d(rng);
  return Tensor::from(ctx, s, v);
}

// Median over reps of the summed device time of the commands `record` adds (after one warm-up).
double time_op(Context& ctx, int reps, const std::function<void()>& record) {
  std::vector<double> times;
  for (int r = 0; r <= reps; ++r) {
    ctx.flush();
    record();
    ctx.flush();
    if (r > 0) times.push_back(ctx.stream().last_device_ms());
  }
  std::sort(times.begin(), times.end());
  return times[times.size() / 2];
}

void run_bench_ops(const BenchOpsOptions& o, const GlobalOptions& g) {
  Context ctx({g.device, true});
  const ops::ConvForwardConfig fwd = ops::conv2d_defaults(ctx.info(), o.fwd);
  const ops::ConvWeightConfig wgt = ops::conv2d_defaults(ctx.info(), o.wgt);
  std::mt19937 rng(7);
  const PeakResult peak = measure_fma_peak(ctx);
  const std::int64_t c = o.channels, n = o.batch;
  Tensor x = random_tensor(ctx, {n, c, o.height, o.width}, rng);
  Tensor w = random_tensor(ctx, {c, c, 3, 3}, rng);
  Tensor dy = random_tensor(ctx, {n, c, o.height, o.width}, rng);
  Tensor y = Tensor::empty(ctx, x.shape());
  Tensor dw = Tensor::empty(ctx, w.shape());
  const double conv_gflop = ops::conv2d_flops(x.shape(), w.shape()) * 1e-9;
  ops::BatchNormArgs bn{Tensor(), Tensor::zeros(ctx, {c}), Tensor::zeros(ctx, {c}), Tensor::full(ctx, {c}, 1.0f)};

  std::vector<Row> rows;
  rows.push_back({"conv2d forward", time_op(ctx, o.reps, [&] { ops::conv2d_forward(x, w, {}, o.dilation, {y}, fwd); }),
                  conv_gflop});
  rows.push_back({"conv2d backward data",
                  time_op(ctx, o.reps, [&] { ops::conv2d_backward_data(dy, w, o.dilation, {y}, fwd); }), conv_gflop});
  rows.push_back({"conv2d backward weight",
                  time_op(ctx, o.reps, [&] { ops::conv2d_backward_weight(x, dy, o.dilation, {dw}, wgt); }),
                  conv_gflop});
  rows.push_back({"batch norm (train)", time_op(ctx, o.reps, [&] { ops::batch_norm_train(x, bn, y, false); }), 0});
  rows.push_back({"leaky relu", time_op(ctx, o.reps, [&] { ops::leaky_relu(x, 0.1f); }), 0});
  rows.push_back({"spatial softmax", time_op(ctx, o.reps, [&] { ops::spatial_softmax(x); }), 0});

  const std::string shape = detail::concat(n, "x", c, "x", o.height, "x", o.width, " d", o.dilation);
  if (o.json) {
    nlohmann::json j;
    j["device"] = ctx.info().name;
    j["device_type"] = ctx.info().type;
    j["timing"] = peak.device_timed ? "device timestamps" : "host wall clock";
    j["fma_peak_gflops"] = peak.gflops;
    j["layer"] = shape;
    j["conv_config"] = {{"forward",
                         {{"cob", fwd.cob},
                          {"pb", fwd.pb},
                          {"lx", fwd.lx},
                          {"sg", fwd.sg},
                          {"px", fwd.px},
                          {"nx", fwd.nx},
                          {"wino", fwd.wino}}},
                        {"backward_weight", {{"cob", wgt.cob}, {"sg", wgt.sg}}}};
    for (auto& r : rows) {
      nlohmann::json e{{"op", r.name}, {"ms", r.ms}};
      if (r.gflop > 0) {
        e["gflops"] = r.gflop / (r.ms * 1e-3);
        e["percent_of_peak"] = 100.0 * r.gflop / (r.ms * 1e-3) / peak.gflops;
      }
      j["ops"].push_back(e);
    }
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf("device: %s (%s), timing by %s\n", ctx.info().name.c_str(), ctx.info().type.c_str(),
              peak.device_timed ? "device timestamps" : "host wall clock");
  std::printf("FMA peak: %.1f GFLOP/s\n", peak.gflops);
  std::printf(
      "layer: %s (conv %.3f GFLOP); forward config cob=%d pb=%d lx=%d sg=%d px=%d nx=%d wino=%d, weight config cob=%d "
      "sg=%d\n\n",
      shape.c_str(), conv_gflop, fwd.cob, fwd.pb, fwd.lx, fwd.sg, fwd.px, fwd.nx, fwd.wino, wgt.cob, wgt.sg);
  std::printf("%-24s %10s %10s %8s\n", "op", "ms", "GFLOP/s", "% peak");
  for (auto& r : rows) {
    if (r.gflop > 0)
      std::printf("%-24s %10.3f %10.1f %7.1f%%\n", r.name.c_str(), r.ms, r.gflop / (r.ms * 1e-3),
                  100.0 * r.gflop / (r.ms * 1e-3) / peak.gflops);
    else
      std::printf("%-24s %10.3f %10s %8s\n", r.name.c_str(), r.ms, "-", "-");
  }
}

}  // namespace

CLI::App* add_bench_command(CLI::App& app, const GlobalOptions& global) {
  auto* bench = app.add_subcommand("bench", "Benchmarks (device time, GFLOP/s against the measured peak)");
  bench->require_subcommand(1);
  auto o = std::make_shared<BenchOpsOptions>();
  auto* cmd = bench->add_subcommand("ops", "Kernels on the reference layer (64 -> 64, 180x120, dilation 4, batch 1)");
  cmd->add_flag("--json", o->json, "Print JSON instead of a table");
  cmd->add_option("--reps", o->reps, "Timed repetitions (median reported)")->check(CLI::Range(1, 1000));
  cmd->add_option("--channels", o->channels, "Input and output channels")->check(CLI::Range(1, 1024));
  cmd->add_option("--batch", o->batch, "Batch size")->check(CLI::Range(1, 1024));
  cmd->add_option("--height", o->height, "Image height")->check(CLI::Range(1, 4096));
  cmd->add_option("--width", o->width, "Image width")->check(CLI::Range(1, 4096));
  cmd->add_option("--dilation", o->dilation, "Dilation")->check(CLI::Range(1, 64));
  cmd->add_option("--cob", o->fwd.cob, "Forward kernel: output channels per invocation (multiple of 4)");
  cmd->add_option("--pb", o->fwd.pb, "Forward kernel: rows per invocation");
  cmd->add_option("--lx", o->fwd.lx, "Forward kernel: workgroup width");
  cmd->add_option("--sg", o->fwd.sg, "Forward kernel: subgroup size for shared weight loads (0: off)");
  cmd->add_option("--px", o->fwd.px, "Forward kernel: the tile kernel with this many columns per invocation (0: off)")
      ->check(CLI::Range(0, 8));
  cmd->add_option("--nx", o->fwd.nx, "Forward kernel: adjacent columns per invocation (1 or 2)")
      ->check(CLI::Range(1, 2));
  cmd->add_option("--wino", o->fwd.wino, "Forward kernel: Winograd F(4x4, 3x3) with 4 (0: direct)")
      ->check(CLI::IsMember({0, 4}));
  cmd->add_option("--wcob", o->wgt.cob, "Weight-gradient kernel: output channels per invocation");
  cmd->add_option("--wsg", o->wgt.sg, "Weight-gradient kernel: subgroup size for shared loads (0: off)");
  cmd->callback([o, &global] { run_bench_ops(*o, global); });
  add_bench_model_command(*bench, global);
  return bench;
}

}  // namespace kp::app
