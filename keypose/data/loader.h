// Builds batches on worker threads while the caller trains. Frames are decoded and resized to
// the model camera once and kept in a memory-bounded cache; samples are cropped and augmented
// from cached frames, which is cheap, so a few cores keep a GPU fed.
//
// Training draws each sample uniformly from a window of the shuffled frame order that slides by
// batch_size / reuse frames per batch: with a cache that holds the whole dataset the window is the
// whole dataset; with a smaller cache each decoded frame serves about `reuse` samples. Sample j of
// batch b is a pure function of (seed, b, j), whatever the thread timing and however the batch is
// split into shards. Evaluation walks every frame once,
// cropping at the labelled centroid, and reports the frames the edge rule drops.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "keypose/data/batch.h"
#include "keypose/data/frame_cache.h"

namespace kp::tod {

struct LoaderOptions {
  int batch_size = 32;
  bool training = true;
  std::uint64_t seed = 1;
  int threads = 0;   // 0: one per core
  int prefetch = 4;  // batches built ahead of the consumer
  std::size_t cache_bytes = std::size_t{4} << 30;
  int reuse = 8;                  // samples per decoded frame when the cache cannot hold the dataset
  std::uint64_t first_batch = 0;  // training: start at this batch (resuming at a step)
  // Training split over `shards` processes (data-parallel): this loader builds samples
  // [shard * batch_size, (shard + 1) * batch_size) of the batch of batch_size * shards that one
  // loader with that batch size builds, so the shards together are exactly that batch.
  int shard = 0, shards = 1;
  bool mirror = false;  // evaluation: every crop mirrored (test-time mirroring; make_eval_sample)
  // Training towards the finder's mask target (find_target: mask): every frame's mask is loaded
  // (and must be there). The trainer's own loader only: validation needs none.
  bool masks = false;
  // (A network that reads depth, ModelConfig::reads_depth, has every frame's depth loaded, and
  // checked for before the first batch, in training and evaluation alike.)
};

struct LoaderStats {
  std::uint64_t batches = 0, samples = 0;
  std::uint64_t dropped = 0;                 // crops rejected by the edge rule (training retries another frame)
  std::vector<std::string> dropped_sources;  // evaluation: the frames left out
  FrameCache::Stats cache;
};

class Loader {
 public:
  Loader(const Dataset& data, const TrainConfig& config, LoaderOptions options);
  ~Loader();
  Loader(const Loader&) = delete;
  Loader& operator=(const Loader&) = delete;

  // The next batch in order; training never ends, evaluation returns nullopt after the last.
  std::optional<HostBatch> next();
  LoaderStats stats() const;
  std::size_t frames() const { return index_.size(); }

 private:
  struct FrameRef {
    std::size_t seq, frame;
  };
  HostBatch build(std::uint64_t b);
  std::size_t frame_at(std::uint64_t position) const;  // position in the endless shuffled order
  int points() const { return parts_.depth ? config_.model.num_points : 0; }
  void work();

  const Dataset& data_;
  TrainConfig config_;
  LoaderOptions opt_;
  CropSpec crop_;
  FrameParts parts_;  // what frames load beside their images: masks (the finder's mask target), depth
  std::vector<FrameRef> index_;
  std::size_t window_ = 0, stride_ = 0;
  std::uint64_t eval_batches_ = 0;
  FrameCache cache_;

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::map<std::uint64_t, HostBatch> done_;
  std::map<std::uint64_t, std::exception_ptr> failed_;
  std::uint64_t next_job_ = 0, consumed_ = 0;
  bool stop_ = false;
  LoaderStats stats_;
  std::vector<std::thread> workers_;
};

}  // namespace kp::tod
