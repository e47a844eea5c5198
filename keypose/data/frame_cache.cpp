#include "keypose/data/frame_cache.h"

#include <chrono>

namespace kp::tod {

FrameCache::FrameCache(std::size_t capacity_bytes, Loader load) : capacity_(capacity_bytes), load_(std::move(load)) {}

std::shared_ptr<const ModelFrame> FrameCache::get(std::size_t key) {
  std::promise<std::shared_ptr<const ModelFrame>> promise;
  Future future;
  {
    std::lock_guard lock(mutex_);
    if (auto it = entries_.find(key); it != entries_.end()) {
      lru_.splice(lru_.begin(), lru_, it->second.lru);
      ++stats_.hits;
      future = it->second.frame;
    } else {
      ++stats_.misses;
      future = promise.get_future().share();
      lru_.push_front(key);
      entries_[key] = {future, 0, lru_.begin()};
      future = Future();  // this thread decodes
    }
  }
  if (future.valid()) return future.get();  // rethrows the decoding thread's error

  const auto t0 = std::chrono::steady_clock::now();
  std::shared_ptr<const ModelFrame> frame;
  try {
    frame = std::make_shared<const ModelFrame>(load_(key));
  } catch (...) {
    promise.set_exception(std::current_exception());
    std::lock_guard lock(mutex_);
    if (auto it = entries_.find(key); it != entries_.end()) {
      lru_.erase(it->second.lru);
      entries_.erase(it);
    }
    throw;
  }
  promise.set_value(frame);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::lock_guard lock(mutex_);
  stats_.decode_ms += ms;
  if (auto it = entries_.find(key); it != entries_.end()) {
    it->second.bytes = frame->bytes();
    stats_.bytes += it->second.bytes;
  }
  evict_locked();
  return frame;
}

void FrameCache::evict_locked() {
  // Drop least recently used, finished frames; users holding one keep it alive.
  auto it = lru_.end();
  while (stats_.bytes > capacity_ && it != lru_.begin()) {
    --it;
    auto e = entries_.find(*it);
    if (e->second.bytes == 0) continue;  // still being decoded
    stats_.bytes -= e->second.bytes;
    ++stats_.evictions;
    entries_.erase(e);
    it = lru_.erase(it);
  }
}

FrameCache::Stats FrameCache::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

}  // namespace kp::tod
