// keypose bench data: how fast the loader makes training batches on this machine: decoding
// frames into the model camera (cold) and cropping + augmenting cached frames (warm), which is
// what a GPU waits on once the frames are cached.
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/config_file.h"
#include "apps/resources.h"
#include "core/error.h"
#include "core/parallel.h"
#include "keypose/data/loader.h"

namespace kp::app {

namespace {

struct BenchDataOptions {
  std::vector<std::string> data{resource_path("tod_sample")};
  std::string config;
  int batch = 32, batches = 20, threads = 0;
  bool json = false;
};

void run_bench_data(const BenchDataOptions& o, const GlobalOptions& g) {
  const tod::Dataset d = tod::read_dataset({o.data.begin(), o.data.end()});
  TrainConfig cfg;
  if (!o.config.empty()) { cfg = read_config(o.config, g).config; }
  tod::LoaderOptions lo;
  lo.batch_size = o.batch;
  lo.threads = o.threads;
  const int threads = worker_count(o.threads);
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  tod::Loader loader(d, cfg, lo);
  loader.next();  // first batch: decodes frames
  const auto t1 = clock::now();
  for (int i = 0; i < o.batches; ++i) loader.next();
  const auto t2 = clock::now();
  const double cold_s = std::chrono::duration<double>(t1 - t0).count();
  const double warm_s = std::chrono::duration<double>(t2 - t1).count();
  const auto st = loader.stats();
  const double samples_per_s = o.batches * o.batch / warm_s;
  const double decode_ms = st.cache.misses ? st.cache.decode_ms / static_cast<double>(st.cache.misses) : 0;
  if (o.json) {
    nlohmann::json j{{"frames", d.frame_count()},
                     {"threads", threads},
                     {"batch_size", o.batch},
                     {"batches", o.batches},
                     {"first_batch_s", cold_s},
                     {"samples_per_s", samples_per_s},
                     {"decode_ms_per_frame", decode_ms},
                     {"frames_decoded", st.cache.misses},
                     {"dropped_by_edge_rule", st.dropped},
                     {"cache_bytes", st.cache.bytes}};
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf("data: %zu frame(s) in %zu sequence(s); %d worker thread(s); batch %d\n", d.frame_count(),
              d.sequences.size(), threads, o.batch);
  std::printf("first batch (decode + resize %llu frame(s), %.1f ms each on one core): %.2f s\n",
              static_cast<unsigned long long>(st.cache.misses), decode_ms, cold_s);
  std::printf("cached frames, crop + augment + batch: %.0f samples/s (%d batches in %.2f s)\n", samples_per_s,
              o.batches, warm_s);
  std::printf("edge rule dropped %llu crop(s); cache holds %.1f MiB\n", static_cast<unsigned long long>(st.dropped),
              st.cache.bytes / 1048576.0);
}

}  // namespace

void add_bench_data_command(CLI::App& bench, const GlobalOptions& global) {
  auto o = std::make_shared<BenchDataOptions>();
  auto* cmd = bench.add_subcommand("data", "Training batches per second from the data loader");
  cmd->add_option("--data", o->data, "TOD folders (default: the bundled sample)")->check(CLI::ExistingDirectory);
  cmd->add_option("--config", o->config, "Training config YAML (default: the reference defaults)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--batch", o->batch, "Batch size")->check(CLI::Range(1, 4096));
  cmd->add_option("--batches", o->batches, "Timed batches")->check(CLI::Range(1, 100000));
  cmd->add_option("--threads", o->threads, "Worker threads (default: one per core)")->check(CLI::Range(0, 256));
  cmd->add_flag("--json", o->json, "Print JSON");
  cmd->callback([o, &global] { run_bench_data(*o, global); });
}

}  // namespace kp::app
