#include "engine/tuning.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace kp {

TuningCache::TuningCache(std::string path) : path_(std::move(path)) {
  if (path_.empty()) return;
  std::ifstream in(path_);
  std::string line;
  while (std::getline(in, line)) {
    const auto eq = line.find(" = ");
    if (eq == std::string::npos) continue;  // a damaged line: ignore it, it gets re-measured
    std::istringstream values(line.substr(eq + 3));
    std::vector<int> v;
    for (int x; values >> x;) v.push_back(x);
    if (!v.empty()) entries_[line.substr(0, eq)] = v;
  }
}

std::optional<std::vector<int>> TuningCache::get(const std::string& key) const {
  std::lock_guard lock(mutex_);
  if (!enabled_) return std::nullopt;
  auto it = entries_.find(key);
  if (it == entries_.end()) return std::nullopt;
  return it->second;
}

void TuningCache::put(const std::string& key, const std::vector<int>& values) {
  std::lock_guard lock(mutex_);
  entries_[key] = values;
  if (path_.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(path_).parent_path(), ec);
  try {
    write_atomically(path_, [&](std::ostream& out) {
      for (const auto& [k, v] : entries_) {
        out << k << " =";
        for (int x : v) out << " " << x;
        out << "\n";
      }
    });
  } catch (const Error&) {
    // The choices stay in memory; the file is only a convenience.
  }
}

}  // namespace kp
