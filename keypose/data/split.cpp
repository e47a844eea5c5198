#include "keypose/data/split.h"

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_yaml.h"

namespace kp::tod {

namespace fs = std::filesystem;

const std::vector<std::string>& split_set_names() {
  static const std::vector<std::string> n{"train", "val", "test_texture", "test_instance"};
  return n;
}

Split read_split(const fs::path& file) {
  const nlohmann::json j = read_json_file(file, "the split file");
  KP_REQUIRE(j.is_object() && j.value("format", "") == "keypose-split", file.string(),
             ": not a keypose split file (no \"format\": \"keypose-split\")");
  Split s;
  s.root = file.parent_path();
  try {
    s.protocol = j.value("protocol", "");
    KP_REQUIRE(j.contains("sets") && j["sets"].is_object(), file.string(), ": no \"sets\" object");
    for (const auto& [name, list] : j["sets"].items()) s.sets[name] = list.get<std::vector<std::string>>();
    if (j.contains("textures"))
      for (const auto& [name, list] : j["textures"].items()) s.textures[name] = list.get<std::vector<int>>();
    if (j.contains("instances"))
      for (const auto& [name, list] : j["instances"].items()) s.instances[name] = list.get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception& e) { throw Error(detail::concat(file.string(), ": ", e.what())); }
  for (const auto& [name, list] : s.sets)
    for (const auto& p : list)
      KP_REQUIRE(!p.empty() && fs::path(p).is_relative() && p.find("..") == std::string::npos, file.string(), ": set '",
                 name, "' holds '", p, "'; paths must stay inside the split file's folder");
  return s;
}

void write_split(const fs::path& file, const Split& s) {
  nlohmann::json j{{"format", "keypose-split"}, {"version", 1}, {"protocol", s.protocol}};
  j["sets"] = nlohmann::json::object();
  for (const auto& name : split_set_names())
    if (auto it = s.sets.find(name); it != s.sets.end()) j["sets"][name] = it->second;
  j["textures"] = s.textures;
  j["instances"] = s.instances;
  const std::string text = j.dump(2) + "\n";
  write_atomically(file, [&](std::ostream& o) { o << text; });
}

std::vector<fs::path> split_set(const Split& s, const std::string& name, const std::string& file) {
  auto it = s.sets.find(name);
  std::string have;
  for (const auto& [n, list] : s.sets)
    have += (have.empty() ? "" : ", ") + n + " (" + std::to_string(list.size()) + ")";
  KP_REQUIRE(it != s.sets.end() && !it->second.empty(), file, ": no sequences in set '", name, "'; it has ", have);
  std::vector<fs::path> out;
  for (const auto& p : it->second) out.push_back(s.root / p);
  return out;
}

}  // namespace kp::tod
