// keypose bench find: what finding the object costs against cropping at a given centre, per
// frame, for a batch of frames: the crop's forward pass, the search pass over the whole model
// image (keypose/find.h) with the search on the host, and the finder's total (search, then a crop
// at the found centre and FindOptions::refine more at the keypoints' centroid). Random weights
// and images: the cost does not depend on them.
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
  bool json = false, no_tune = false, profile = false;
};

void run_bench_find(const BenchFindOptions& o, const GlobalOptions& g) {
  Context ctx({g.device});
  TrainConfig cfg = read_config(o.config, g).config;
  cfg.model.loss_find = std::max(cfg.model.loss_find, 1.0);  // a model with the finder's head
  const ModelSpec spec = model_spec(cfg, 2);
  KeyPoseModel model(ctx, spec, 1);
  const tod::ModelCamera& mc = cfg.model_camera;
  const int w = mc.width, h = mc.height, sw = w - spec.crop_offset, n = o.batch;
  if (!o.no_tune) {  // both shapes' fastest kernels, as keypose train and predict use theirs
    model.tune(ctx, n, false);
    model.tune_search(ctx, n, h, sw, search_window(spec, w, h));
    model.tune_search(ctx, n, h, sw, {0, 0, h, sw});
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
  const ops::Window where = search_window(spec, w, h), whole{0, 0, h, sw};
  auto search_pass = [&](const ops::Window& window, bool host) {
    const auto t0 = std::chrono::steady_clock::now();
    Tape tape;
    tape.set_enabled(false);
    const std::vector<float> m = model.search_map(tape, images, window)->value.download();
    const auto t1 = std::chrono::steady_clock::now();
    if (host) {  // the search on the host, as search_pairs does
      for (int b = 0; b < n; ++b)
        search_map(m.data() + std::size_t(b * window.h * window.w), sw, h, spec, w, {}, window);
      host_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count());
    }
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  crop_pass();
  search_pass(where, true);  // first runs: pipelines built, memory allocated
  search_pass(whole, false);
  std::vector<double> crop_ms, search_ms, whole_ms;
  for (int r = 0; r < o.reps; ++r) {
    crop_ms.push_back(crop_pass());
    search_ms.push_back(search_pass(where, true));
    whole_ms.push_back(search_pass(whole, false));
  }
  const int crops_per_frame = 1 + FindOptions{}.refine;
  if (o.profile) {  // one profiled pass of each: device time per dispatch
    for (const ops::Window& window : {where, whole}) {
      ctx.stream().set_profiling(true);
      search_pass(window, false);
      std::printf("profiled search, map %lldx%lld:\n", static_cast<long long>(window.w),
                  static_cast<long long>(window.h));
      for (const auto& t : ctx.stream().last_profile()) std::printf("  %-40s %8.3f ms\n", t.label.c_str(), t.ms);
      ctx.stream().set_profiling(false);
    }
  }
  const double crop = median(crop_ms) / n, search = median(search_ms) / n, finder = search + crops_per_frame * crop,
               host = median(host_ms) / n, every_pixel = median(whole_ms) / n;
  if (o.json) {
    std::printf("%s\n", nlohmann::json{{"device", ctx.info().name},
                                       {"model_image", {w, h}},
                                       {"crop", {spec.crop_width, spec.crop_height}},
                                       {"batch", n},
                                       {"crop_ms_per_frame", crop},
                                       {"search_ms_per_frame", search},
                                       {"host_search_ms_per_frame", host},
                                       {"whole_image_search_ms_per_frame", every_pixel},
                                       {"crops_per_frame", crops_per_frame},
                                       {"finder_ms_per_frame", finder},
                                       {"finder_over_crop", finder / crop}}
                            .dump(2)
                            .c_str());
    return;
  }
  std::printf("device: %s; model image %dx%d, crop %dx%d, batch %d, median of %d\n", ctx.info().name.c_str(), w, h,
              spec.crop_width, spec.crop_height, n, o.reps);
  std::printf("one crop:           %8.2f ms per frame\n", crop);
  std::printf(
      "search:             %8.2f ms per frame (each layer on the window the next reads; the host's search "
      "%.2f ms of it)\n",
      search, host);
  std::printf("  every layer on the whole image: %.2f ms per frame (%.2fx the windowed search)\n", every_pixel,
              every_pixel / search);
  std::printf("finder (+ %d crops): %7.2f ms per frame: %.1fx one crop\n", crops_per_frame, finder, finder / crop);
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
  cmd->add_flag("--profile", o->profile, "Also print the device time of each dispatch of one search pass");
  cmd->add_flag("--json", o->json, "Print JSON");
  cmd->callback([o, &global] { run_bench_find(*o, global); });
}

}  // namespace kp::app
