#include "core/unknown_keys.h"

#include <algorithm>
#include <cctype>

#include "core/error.h"

namespace kp {

namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Levenshtein distance, one row at a time.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace

std::string closest_name(const std::string& word, const std::vector<std::string>& known) {
  const std::string w = lower(word);
  std::string best;
  std::size_t best_d = SIZE_MAX;
  for (const auto& k : known) {
    const std::size_t d = edit_distance(w, lower(k));
    if (d < best_d) {
      best_d = d;
      best = k;
    }
  }
  return best_d <= std::max<std::size_t>(2, w.size() / 3) ? best : "";
}

void check_keys(const YAML::Node& node, const std::vector<std::string>& known, const std::string& file,
                const std::string& prefix, bool lenient, std::vector<std::string>* warnings) {
  if (!node.IsMap()) return;
  for (const auto& kv : node) {
    const std::string key = kv.first.Scalar();
    if (std::find(known.begin(), known.end(), key) != known.end()) continue;
    const std::string near = closest_name(key, known);
    std::string all;
    for (const auto& k : known) all += (all.empty() ? "" : ", ") + prefix + k;
    const std::string message =
        detail::concat(file, ":", kv.first.Mark().line + 1, ": unknown key '", prefix, key, "'",
                       near.empty() ? "; the keys here are " + all : "; did you mean '" + prefix + near + "'?");
    if (!lenient) throw Error(message + " (--lenient reads the file with unknown keys ignored)");
    if (warnings) warnings->push_back(message + " (ignored: --lenient)");
  }
}

}  // namespace kp
