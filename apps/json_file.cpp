#include "apps/json_file.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_yaml.h"

namespace kp::app {

nlohmann::json read_json_file(const std::filesystem::path& p, const std::string& if_missing) {
  KP_REQUIRE(std::filesystem::exists(p), p.string(), ": missing", if_missing);
  return kp::read_json_file(p, "the file");
}

void write_json_file(const std::filesystem::path& p, const nlohmann::json& j) {
  const std::string text = j.dump(2) + "\n";
  write_atomically(p, [&](std::ostream& out) { out << text; });
}

}  // namespace kp::app
