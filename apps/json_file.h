// JSON files the commands read and write: a read error names the file (and what to do when it
// is missing); a write is pretty-printed and whole or not at all.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace kp::app {

// `if_missing` follows "<file>: missing" in the error, e.g. "; run `keypose label detect` first".
nlohmann::json read_json_file(const std::filesystem::path& p, const std::string& if_missing);
void write_json_file(const std::filesystem::path& p, const nlohmann::json& j);

}  // namespace kp::app
