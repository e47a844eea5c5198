// Kernel variant choices measured on this device, keyed by op and shape, kept in the cache
// folder (next to the pipeline cache) so a device is tuned once. Lines of "key = v1 v2 ...".
#pragma once

#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace kp {

class TuningCache {
 public:
  explicit TuningCache(std::string path);  // empty path: in memory only
  std::optional<std::vector<int>> get(const std::string& key) const;
  void put(const std::string& key, const std::vector<int>& values);  // saves the file (atomically)
  const std::string& path() const { return path_; }
  // Off: get() finds nothing, so every op runs its default variant (for A/B measurements).
  void set_enabled(bool on) { enabled_ = on; }
  bool enabled() const { return enabled_; }

 private:
  std::string path_;
  std::map<std::string, std::vector<int>> entries_;
  bool enabled_ = true;
  mutable std::mutex mutex_;
};

}  // namespace kp
