// Keys a file does not know are typos until shown otherwise: `num_filter: 16` silently trained the
// default 48-channel model, `tagsize: 0.03` silently used 0.05. One check for every YAML loader:
// the unknown key named with its file and line and the closest known key ("did you mean").
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>
#include <vector>

namespace kp {

// The known name closest to `word` by edit distance (case-insensitive), if it is near enough to
// be a typo of it (at most 2 edits, or a third of the word's length); "" otherwise.
std::string closest_name(const std::string& word, const std::vector<std::string>& known);

// Every key of the mapping `node` that is not in `known`, as "<file>:<line>: unknown key
// '<prefix><key>'; did you mean '<prefix><closest>'?" (or with the known keys listed). Throws the
// first as kp::Error unless `lenient`, in which case all are appended to `warnings`.
void check_keys(const YAML::Node& node, const std::vector<std::string>& known, const std::string& file,
                const std::string& prefix, bool lenient, std::vector<std::string>* warnings);

}  // namespace kp
