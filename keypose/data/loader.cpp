#include "keypose/data/loader.h"

#include <algorithm>
#include <numeric>
#include <random>

#include "core/error.h"
#include "core/parallel.h"
#include "keypose/data/image_io.h"
#include "keypose/data/seed_mix.h"

namespace kp::tod {

namespace {
std::uint64_t seed_of(std::uint64_t seed, std::uint64_t a, std::uint64_t b) {
  return mix64(mix64(mix64(seed) ^ a) ^ b);
}

constexpr std::uint64_t kMaxAttempts = 64;
}  // namespace

Loader::Loader(const Dataset& data, const TrainConfig& config, LoaderOptions options)
    : data_(data),
      config_(config),
      opt_(options),
      crop_(crop_spec(config.model)),
      parts_{options.training && options.masks && config.model.trains_find_mask(),
             config.model.reads_depth() ? std::optional(config.model.depth) : std::nullopt},
      cache_(options.cache_bytes, [this](std::size_t i) {
        const FrameRef& r = index_[i];
        return load_model_frame(data_.sequences[r.seq], data_.sequences[r.seq].frames[r.frame], config_.model_camera,
                                parts_);
      }) {
  if (parts_.depth) prepare_exr_codec();  // before the workers start (it sets an environment variable)
  KP_REQUIRE(opt_.batch_size >= 1, "loader: batch size must be positive, got ", opt_.batch_size);
  KP_REQUIRE(opt_.reuse >= 1 && opt_.prefetch >= 1, "loader: reuse and prefetch must be positive");
  KP_REQUIRE(opt_.shards >= 1 && opt_.shard >= 0 && opt_.shard < opt_.shards, "loader: shard ", opt_.shard, " of ",
             opt_.shards, " does not exist");
  for (std::size_t s = 0; s < data.sequences.size(); ++s)
    for (std::size_t f = 0; f < data.sequences[s].frames.size(); ++f) index_.push_back({s, f});
  KP_REQUIRE(!index_.empty(), "loader: the dataset has no frames");
  // Every training frame's mask is checked for here, so that a missing one stops the run before
  // its first step, not hours into it.
  for (const FrameRef& r : index_) {
    const Sequence& seq = data.sequences[r.seq];
    if (parts_.mask) require_mask(seq, seq.frames[r.frame]);
    if (parts_.depth) require_depth(seq, seq.frames[r.frame], *parts_.depth);
  }
  // 6 bytes a pixel for the pair; 4 more for a depth image.
  const std::size_t frame_bytes =
      static_cast<std::size_t>(config.model_camera.width) * config.model_camera.height * (parts_.depth ? 10 : 6);
  const std::size_t fit = std::max<std::size_t>(1, opt_.cache_bytes / frame_bytes);
  if (fit >= index_.size()) {
    window_ = index_.size();
    stride_ = index_.size();
  } else {
    const std::size_t global = static_cast<std::size_t>(opt_.batch_size) * static_cast<std::size_t>(opt_.shards);
    window_ = std::max(fit, global);
    stride_ = std::max<std::size_t>(1, global / static_cast<std::size_t>(opt_.reuse));
  }
  eval_batches_ = (index_.size() + opt_.batch_size - 1) / opt_.batch_size;
  if (opt_.training) next_job_ = consumed_ = opt_.first_batch;
  const int threads = worker_count(opt_.threads);
  for (int t = 0; t < threads; ++t) workers_.emplace_back([this] { work(); });
}

Loader::~Loader() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  for (auto& w : workers_) w.join();
}

std::size_t Loader::frame_at(std::uint64_t position) const {
  // The endless order: epoch after epoch, each a fresh permutation of all frames.
  const std::uint64_t n = index_.size();
  const std::uint64_t epoch = position / n;
  std::vector<std::size_t> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::mt19937_64 rng(seed_of(opt_.seed, 0xe90c, epoch));
  std::shuffle(perm.begin(), perm.end(), rng);
  return perm[position % n];
}

HostBatch Loader::build(std::uint64_t b) {
  std::vector<Sample> samples;
  std::uint64_t dropped = 0;
  std::vector<std::string> dropped_sources;
  if (opt_.training) {
    const std::uint64_t base = b * stride_;
    // Permutations of the epochs this window spans, computed once per batch.
    std::map<std::uint64_t, std::size_t> memo;
    auto frame = [&](std::uint64_t pos) {
      auto it = memo.find(pos);
      if (it == memo.end()) it = memo.emplace(pos, frame_at(pos)).first;
      return it->second;
    };
    for (int i = 0; i < opt_.batch_size; ++i) {
      // Sample j of the whole batch draws from its own generator: a shard builds its samples alone.
      const std::uint64_t j = static_cast<std::uint64_t>(opt_.shard) * opt_.batch_size + i;
      std::mt19937_64 pick(seed_of(mix64(opt_.seed ^ 0xba7c), b, j));
      std::string last_drop;
      for (std::uint64_t attempt = 0;; ++attempt) {
        KP_REQUIRE(attempt < kMaxAttempts, "loader: ", kMaxAttempts,
                   " frames in a row give no sample (the last: ", last_drop,
                   "); are the labels in the image, is there depth in the crops?");
        const std::uint64_t pos = base + std::uniform_int_distribution<std::uint64_t>(0, window_ - 1)(pick);
        auto f = cache_.get(frame(pos));
        SampleResult r = make_training_sample(*f, config_.augment, crop_,
                                              seed_of(opt_.seed, b, j * kMaxAttempts + attempt), points());
        if (r.sample) {
          samples.push_back(std::move(*r.sample));
          break;
        }
        last_drop = r.dropped;
        ++dropped;
      }
    }
  } else {
    const std::size_t begin = b * opt_.batch_size, end = std::min(index_.size(), begin + opt_.batch_size);
    for (std::size_t i = begin; i < end; ++i) {
      SampleResult r = make_eval_sample(*cache_.get(i), crop_, opt_.mirror, points());
      if (r.sample) {
        samples.push_back(std::move(*r.sample));
      } else {
        ++dropped;
        dropped_sources.push_back(r.dropped);
      }
    }
  }
  HostBatch batch;
  if (!samples.empty()) batch = assemble_batch(samples);
  std::lock_guard lock(mutex_);
  stats_.dropped += dropped;
  stats_.dropped_sources.insert(stats_.dropped_sources.end(), dropped_sources.begin(), dropped_sources.end());
  return batch;
}

void Loader::work() {
  for (;;) {
    std::uint64_t b;
    {
      std::unique_lock lock(mutex_);
      cv_.wait(lock, [&] {
        return stop_ || (next_job_ < consumed_ + opt_.prefetch && (opt_.training || next_job_ < eval_batches_));
      });
      if (stop_) return;
      b = next_job_++;
    }
    try {
      HostBatch batch = build(b);
      std::lock_guard lock(mutex_);
      done_[b] = std::move(batch);
    } catch (...) {
      std::lock_guard lock(mutex_);
      failed_[b] = std::current_exception();
    }
    cv_.notify_all();
  }
}

std::optional<HostBatch> Loader::next() {
  std::unique_lock lock(mutex_);
  for (;;) {
    if (!opt_.training && consumed_ >= eval_batches_) return std::nullopt;
    cv_.wait(lock, [&] { return done_.count(consumed_) || failed_.count(consumed_); });
    if (auto f = failed_.find(consumed_); f != failed_.end()) {
      auto e = f->second;
      failed_.erase(f);
      ++consumed_;
      cv_.notify_all();
      std::rethrow_exception(e);
    }
    auto node = done_.extract(consumed_);
    ++consumed_;
    cv_.notify_all();
    if (node.mapped().size == 0) continue;  // an evaluation batch whose frames were all dropped
    ++stats_.batches;
    stats_.samples += static_cast<std::uint64_t>(node.mapped().size);
    return std::move(node.mapped());
  }
}

LoaderStats Loader::stats() const {
  std::lock_guard lock(mutex_);
  LoaderStats s = stats_;
  s.cache = cache_.stats();
  return s;
}

}  // namespace kp::tod
