#include "engine/recording.h"

namespace kp {

void Recording::use(std::uint64_t id) {
  std::lock_guard lock(mutex_);
  used_.insert(id);
}

void Recording::retire(std::uint64_t id, const MemoryPool::Allocation& a) {
  std::lock_guard lock(mutex_);
  if (used_.count(id) || aliased_.count(id)) retired_.push_back({a.block, a.offset, a.offset + a.size});
}

bool Recording::adopt(std::uint64_t id, const MemoryPool::Allocation& a) {
  std::lock_guard lock(mutex_);
  for (const Range& r : retired_) {
    if (r.block == a.block && a.offset < r.end && r.begin < a.offset + a.size) {
      aliased_.insert(id);
      return true;
    }
  }
  return false;
}

bool Recording::busy(std::uint64_t id) const {
  std::lock_guard lock(mutex_);
  return used_.count(id) || aliased_.count(id);
}

void Recording::clear() {
  std::lock_guard lock(mutex_);
  used_.clear();
  aliased_.clear();
  retired_.clear();
}

}  // namespace kp
