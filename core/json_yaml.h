// JSON and YAML read from files or strings, with errors that name the file and, for a syntax
// error, its line and column ("board.yaml:3:7: ..."), so that every loader reports alike.
#pragma once

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace kp {

// The whole file; "<file>: cannot open <what>" if it cannot be read.
std::string read_text_file(const std::filesystem::path& file, const std::string& what);

// Parsed JSON; a syntax error throws "<name>:<line>:<column>: <what went wrong>".
nlohmann::json parse_json(const std::string& text, const std::string& name);
nlohmann::json read_json_file(const std::filesystem::path& file, const std::string& what);

// Parsed YAML; a syntax error throws "<name>:<line>:<column>: <what went wrong>".
YAML::Node parse_yaml(const std::string& text, const std::string& name);
YAML::Node read_yaml_file(const std::filesystem::path& file, const std::string& what);

}  // namespace kp
