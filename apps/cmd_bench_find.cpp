// keypose bench find: what finding the object costs against cropping at a given centre, per
// frame, for a batch of frames: the crop's forward pass, the search pass over the whole model
// image (keypose/find.h) with the search on the host, and the finder's total (search, then one
// crop at the found centre). Random weights and images: the cost does not depend on them.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <random>

#include "apps/commands.h"
#include "apps/config_file.h"
#include "core/order_statistics.h"
#include "keypose/find.h"

namespace kp::app {

namespace {

struct BenchFindOptions {
  std::string config;
  int batch = 8, reps = 5;
  bool json = false, no_tune = false;
};

void run_bench_find(const BenchFindOptions& o, const GlobalOptions& g) {
  Context ctx({g.device});
  TrainConfig cfg = read_config(o.config, g).config;
  const ModelSpec spec = model_spec(cfg, 2);
  KeyPoseModel model(ctx, spec, 1);
  const tod::ModelCamera& mc = cfg.model_camera;
  const int w = mc.width, h = mc.height, sw = w - spec.crop_offset, n = o.batch;
  if (!o.no_tune) {  // both shapes' fastest kernels, as keypose train and predict use theirs
    model.tune(ctx, n, false);
    model.tune_at(ctx, n, h, sw, false);
  }
  ctx.tuning().set_enabled(!o.no_tune);
  std::mt19937 rng(3);
  std::normal_distribution<float> nd;
  auto random = [&](std::size_t count) {
    std::vector<float> v(count);
    for (auto& x : v) x = nd(rng);
    return v;
  };
  const Var crops = make_var(Tensor::from(ctx, {n, 6, spec.crop_height, spec.crop_width},
                                          random(std::size_t(n) * 6 * spec.crop_height * spec.crop_width)));
  const Var images = make_var(Tensor::from(ctx, {n, 6, h, sw}, random(std::size_t(n) * 6 * h * sw)));
  // Wall time of each: the submit and the download, and for the search the host's search too.
  auto crop_pass = [&] {
    const auto t0 = std::chrono::steady_clock::now();
    Tape tape;
    tape.set_enabled(false);
    model.forward(tape, crops, false).uvd->value.download();
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  std::vector<double> host_ms;
  auto search_pass = [&] {
    const auto t0 = std::chrono::steady_clock::now();
    Tape tape;
    tape.set_enabled(false);
    const std::vector<float> l = model.search_logits(tape, images)->value.download();
    const auto t1 = std::chrono::steady_clock::now();
    for (int b = 0; b < n; ++b)
      search_logits(l.data() + std::size_t(b) * spec.num_kp * sw * h, spec.num_kp, sw, h, spec, w, {});
    const auto t2 = std::chrono::steady_clock::now();
    host_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
    return std::chrono::duration<double, std::milli>(t2 - t0).count();
  };
  crop_pass();
  search_pass();  // first runs: pipelines built, memory allocated
  std::vector<double> crop_ms, search_ms;
  for (int r = 0; r < o.reps; ++r) {
    crop_ms.push_back(crop_pass());
    search_ms.push_back(search_pass());
  }
  const double crop = median(crop_ms) / n, search = median(search_ms) / n, finder = search + crop,
               host = median(host_ms) / n;
  if (o.json) {
    std::printf("%s\n", nlohmann::json{{"device", ctx.info().name},
                                       {"model_image", {w, h}},
                                       {"crop", {spec.crop_width, spec.crop_height}},
                                       {"batch", n},
                                       {"crop_ms_per_frame", crop},
                                       {"search_ms_per_frame", search},
                                       {"host_search_ms_per_frame", host},
                                       {"finder_ms_per_frame", finder},
                                       {"finder_over_crop", finder / crop}}
                            .dump(2)
                            .c_str());
    return;
  }
  std::printf("device: %s; model image %dx%d, crop %dx%d, batch %d, median of %d\n", ctx.info().name.c_str(), w, h,
              spec.crop_width, spec.crop_height, n, o.reps);
  std::printf("one crop:           %8.2f ms per frame\n", crop);
  std::printf("search:             %8.2f ms per frame (the whole pair; the host's search %.2f ms of it)\n", search,
              host);
  std::printf("finder (+ 1 crop):  %8.2f ms per frame: %.1fx one crop\n", finder, finder / crop);
}

}  // namespace

void add_bench_find_command(CLI::App& bench, const GlobalOptions& global) {
  auto o = std::make_shared<BenchFindOptions>();
  auto* cmd = bench.add_subcommand("find", "The finder's cost per frame against one crop's forward pass");
  cmd->add_option("--config", o->config, "Training config of the model (its model camera and crop)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--batch", o->batch, "Frames per pass")->check(CLI::Range(1, 256));
  cmd->add_option("--reps", o->reps, "Timed repetitions (median reported)")->check(CLI::Range(1, 1000));
  cmd->add_flag("--no-tune", o->no_tune, "Use the default kernel variants (no autotuning)");
  cmd->add_flag("--json", o->json, "Print JSON");
  cmd->callback([o, &global] { run_bench_find(*o, global); });
}

}  // namespace kp::app
