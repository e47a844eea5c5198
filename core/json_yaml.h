// JSON and YAML read from files or strings, with errors that name the file and, for a syntax
// error, its line and column ("board.yaml:3:7: ..."), so that every loader reports alike.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace kp {

// The whole file; "<file>: cannot open <what>" if it cannot be read.
std::string read_text_file(const std::filesystem::path& file, const std::string& what);

// Parsed JSON; a syntax error throws "<name>:<line>:<column>: <what went wrong>".
nlohmann::json parse_json(const std::string& text, const std::string& name);
nlohmann::json read_json_file(const std::filesystem::path& file, const std::string& what);

// An integer field of `j` within [lo, hi]. A fraction, a number out of range or another type is a
// kp::Error naming `where` and the key: never nlohmann's silent (or, beyond int's range,
// undefined) conversion of a double.
std::int64_t json_int(const nlohmann::json& j, const char* key, const std::string& where, std::int64_t lo,
                      std::int64_t hi);
std::vector<int> json_ints(const nlohmann::json& j, const char* key, const std::string& where, int lo, int hi);

// Parsed YAML; a syntax error throws "<name>:<line>:<column>: <what went wrong>".
YAML::Node parse_yaml(const std::string& text, const std::string& name);
YAML::Node read_yaml_file(const std::filesystem::path& file, const std::string& what);

}  // namespace kp
