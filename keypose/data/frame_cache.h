// Frames in the model camera, decoded once and kept while they fit in a byte budget (least
// recently used go first). Safe to use from many threads; a frame being decoded by one thread is
// waited for, not decoded twice.
#pragma once

#include <cstdint>
#include <functional>
#include <future>
#include <list>
#include <memory>
#include <mutex>
#include <unordered_map>

#include "keypose/data/sample.h"

namespace kp::tod {

class FrameCache {
 public:
  using Loader = std::function<ModelFrame(std::size_t)>;
  FrameCache(std::size_t capacity_bytes, Loader load);

  std::shared_ptr<const ModelFrame> get(std::size_t key);

  struct Stats {
    std::uint64_t hits = 0, misses = 0, evictions = 0;
    std::size_t bytes = 0;
    double decode_ms = 0;  // summed over threads
  };
  Stats stats() const;

 private:
  using Future = std::shared_future<std::shared_ptr<const ModelFrame>>;
  struct Entry {
    Future frame;
    std::size_t bytes = 0;
    std::list<std::size_t>::iterator lru;
  };
  void evict_locked();

  std::size_t capacity_;
  Loader load_;
  mutable std::mutex mutex_;
  std::unordered_map<std::size_t, Entry> entries_;
  std::list<std::size_t> lru_;  // most recent first
  Stats stats_;
};

}  // namespace kp::tod
