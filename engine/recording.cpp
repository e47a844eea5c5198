#include "engine/recording.h"

#include <algorithm>

namespace kp {

void Recording::use(std::uint64_t id) {
  std::lock_guard lock(mutex_);
  used_.insert(id);
}

void Recording::retire(std::uint64_t id, const MemoryPool::Allocation& a) {
  std::lock_guard lock(mutex_);
  if (!live_.empty())
    if (const auto it = live_.find(a.block->address + a.offset); it != live_.end() && it->second.id == id)
      live_.erase(it);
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

void Recording::live(std::uint64_t id, std::uint64_t address, std::uint64_t bytes) {
  std::lock_guard lock(mutex_);
  live_[address] = {address + std::max<std::uint64_t>(bytes, 1), id};
}

std::uint64_t Recording::owner(std::uint64_t address) const {
  std::lock_guard lock(mutex_);
  auto it = live_.upper_bound(address);
  if (it == live_.begin()) return 0;
  --it;
  return address < it->second.end ? it->second.id : 0;
}

}  // namespace kp
