#include "core/json_yaml.h"

#include <fstream>
#include <sstream>

#include "core/error.h"

namespace kp {

std::string read_text_file(const std::filesystem::path& file, const std::string& what) {
  std::ifstream in(file, std::ios::binary);
  KP_REQUIRE(in, file.string(), ": cannot open ", what);
  std::ostringstream text;
  text << in.rdbuf();
  KP_REQUIRE(!in.bad(), file.string(), ": cannot read ", what);
  return text.str();
}

nlohmann::json parse_json(const std::string& text, const std::string& name) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is 1-based: the line and column of the byte the parser stopped at.
    const std::size_t at = std::min(text.size(), e.byte > 0 ? e.byte - 1 : 0);
    std::size_t line = 1, column = 1;
    for (std::size_t i = 0; i < at; ++i) {
      if (text[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    // nlohmann's message: "[json.exception.parse_error.101] parse error at line L, column C: why".
    std::string why = e.what();
    if (const auto p = why.find("column "); p != std::string::npos)
      if (const auto q = why.find(": ", p); q != std::string::npos) why = why.substr(q + 2);
    throw Error(detail::concat(name, ":", line, ":", column, ": ", why));
  }
}

nlohmann::json read_json_file(const std::filesystem::path& file, const std::string& what) {
  return parse_json(read_text_file(file, what), file.string());
}

YAML::Node parse_yaml(const std::string& text, const std::string& name) {
  try {
    return YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw Error(detail::concat(name, ":", e.mark.line + 1, ":", e.mark.column + 1, ": ", e.msg));
  }
}

YAML::Node read_yaml_file(const std::filesystem::path& file, const std::string& what) {
  return parse_yaml(read_text_file(file, what), file.string());
}

}  // namespace kp
