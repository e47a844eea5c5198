// JSON and YAML loading: values come through, and a syntax error names the file, the line and
// the column where the parser stopped; a missing file names itself and what it was meant to be.
#include "core/json_yaml.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <fstream>

#include "tests/expect_error.h"

namespace kp {
namespace {

namespace fs = std::filesystem;
using test::expect_error;

TEST(JsonYaml, ParsesValues) {
  EXPECT_EQ(parse_json(R"({"a": [1, 2], "b": "x"})", "t.json").at("a").at(1), 2);
  const YAML::Node y = parse_yaml("a: [1, 2]\nb: x\n", "t.yaml");
  EXPECT_EQ(y["a"][1].as<int>(), 2);
  EXPECT_EQ(y["b"].as<std::string>(), "x");
}

TEST(JsonYaml, SyntaxErrorsNameFileLineAndColumn) {
  // Line 3, column 8: the stray 'x' after "b": .
  expect_error([] { parse_json("{\n  \"a\": 1,\n  \"b\": x\n}\n", "clicks.json"); }, {"clicks.json:3:8: "});
  expect_error([] { parse_json("", "empty.json"); }, {"empty.json:1:1: "});
  // An unclosed flow sequence: yaml-cpp stops at the end of line 2.
  expect_error([] { parse_yaml("family: tag36h11\ntags: [1, 2\n", "board.yaml"); }, {"board.yaml:"});
  expect_error([] { parse_yaml("a: b: c\n", "bad.yaml"); }, {"bad.yaml:1:5: "});
}

TEST(JsonYaml, FilesAreNamedInErrors) {
  const fs::path dir = fs::temp_directory_path() / ("kp_json_yaml_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  expect_error([&] { read_json_file(dir / "nothing.json", "the split file"); },
               {(dir / "nothing.json").string(), "cannot open the split file"});
  std::ofstream(dir / "bad.yaml") << "ok: 1\nnot: [closed\n";
  expect_error([&] { read_yaml_file(dir / "bad.yaml", "the board file"); }, {(dir / "bad.yaml").string() + ":"});
  std::ofstream(dir / "good.json") << R"({"k": 3})";
  EXPECT_EQ(read_json_file(dir / "good.json", "a file").at("k"), 3);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace kp
