// Split files: what is written reads back, set paths resolve beside the file, and a damaged or
// hostile file gives an error naming the file and the problem.
#include <gtest/gtest.h>

#include <fstream>
#include <unistd.h>

#include "keypose/data/split.h"
#include "tests/expect_error.h"

namespace kp::tod {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("keypose_split_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d / name;
}

void write_text(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

TEST(Split, RoundTripsAndResolvesBesideTheFile) {
  Split s;
  s.protocol = "one texture held out";
  s.sets["train"] = {"mug_0/texture_0_pose_0", "mug_0/texture_1_pose_0"};
  s.sets["test_texture"] = {"mug_0/texture_2_pose_0"};
  s.textures["test"] = {2};
  s.instances["train"] = {"mug_0"};
  const fs::path file = scratch("round.json");
  write_split(file, s);
  const Split r = read_split(file);
  EXPECT_EQ(r.sets, s.sets);
  EXPECT_EQ(r.textures, s.textures);
  EXPECT_EQ(r.instances, s.instances);
  EXPECT_EQ(r.protocol, s.protocol);
  const auto train = split_set(r, "train", file.string());
  ASSERT_EQ(train.size(), 2u);
  EXPECT_EQ(train[1], file.parent_path() / "mug_0/texture_1_pose_0");
  test::expect_error([&] { split_set(r, "val", file.string()); },
                     {"round.json", "no sequences in set 'val'", "train (2)"});
}

TEST(Split, BadFilesGiveClearErrors) {
  const fs::path bad = scratch("bad.json");
  write_text(bad, "{\"format\": \"keypose-split\", \"sets\": {\"train\": [\"a\"");
  test::expect_error([&] { read_split(bad); }, {"bad.json:1:51: ", "unexpected end of input"});
  write_text(bad, "{\"sets\": {}}");
  test::expect_error([&] { read_split(bad); }, {"bad.json", "not a keypose split file"});
  write_text(bad, "{\"format\": \"keypose-split\", \"sets\": {\"train\": [\"../../etc\"]}}");
  test::expect_error([&] { read_split(bad); }, {"bad.json", "'../../etc'", "inside the split file's folder"});
  write_text(bad, "{\"format\": \"keypose-split\", \"sets\": {\"train\": [\"/abs/path\"]}}");
  test::expect_error([&] { read_split(bad); }, {"'/abs/path'"});
  write_text(bad, "{\"format\": \"keypose-split\", \"sets\": {\"train\": 3}}");
  test::expect_error([&] { read_split(bad); }, {"bad.json"});
  test::expect_error([&] { read_split(scratch("missing.json")); }, {"missing.json", "cannot open"});
  fs::remove_all(bad.parent_path());
}

}  // namespace
}  // namespace kp::tod
