#include "apps/json_file.h"

#include <fstream>

#include "core/error.h"
#include "core/atomic_file.h"

namespace kp::app {

nlohmann::json read_json_file(const std::filesystem::path& p, const std::string& if_missing) {
  std::ifstream in(p);
  KP_REQUIRE(in, p.string(), ": missing", if_missing);
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(detail::concat(p.string(), ": malformed JSON (", e.what(), ")"));
  }
}

void write_json_file(const std::filesystem::path& p, const nlohmann::json& j) {
  const std::string text = j.dump(2) + "\n";
  write_atomically(p, [&](std::ostream& out) { out << text; });
}

}  // namespace kp::app
