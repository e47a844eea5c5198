#include "core/json_yaml.h"

#include <cstdint>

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
  } catch (const nlohmann::json::exception& e) {
    // Not a syntax error but a value the parser cannot hold (a number beyond double's range).
    std::string why = e.what();
    if (const auto p = why.find("] "); p != std::string::npos) why = why.substr(p + 2);
    throw Error(detail::concat(name, ": ", why));
  }
}

nlohmann::json read_json_file(const std::filesystem::path& file, const std::string& what) {
  return parse_json(read_text_file(file, what), file.string());
}

namespace {

std::int64_t checked_int(const nlohmann::json& v, const std::string& what, std::int64_t lo, std::int64_t hi) {
  KP_REQUIRE(v.is_number_integer(), what, " must be an integer, not ", v.dump());
  const std::int64_t x =
      v.is_number_unsigned() && v.get<std::uint64_t>() > std::uint64_t{INT64_MAX} ? INT64_MAX : v.get<std::int64_t>();
  KP_REQUIRE(x >= lo && x <= hi, what, " is ", v.dump(), ", outside ", lo, "..", hi);
  return x;
}

}  // namespace

std::int64_t json_int(const nlohmann::json& j, const char* key, const std::string& where, std::int64_t lo,
                      std::int64_t hi) {
  KP_REQUIRE(j.is_object() && j.contains(key), where, ": '", key, "' is missing");
  return checked_int(j.at(key), detail::concat(where, ": '", key, "'"), lo, hi);
}

std::vector<int> json_ints(const nlohmann::json& j, const char* key, const std::string& where, int lo, int hi) {
  KP_REQUIRE(j.is_object() && j.contains(key), where, ": '", key, "' is missing");
  const auto& a = j.at(key);
  KP_REQUIRE(a.is_array(), where, ": '", key, "' must be a list of integers");
  std::vector<int> out;
  for (const auto& v : a)
    out.push_back(static_cast<int>(checked_int(v, detail::concat(where, ": '", key, "'"), lo, hi)));
  return out;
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
