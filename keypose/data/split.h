// A split file (split.json) in the paper's protocol: which sequences of a corpus train a model,
// which select among its checkpoints, and which test it, at two levels:
//   test_texture   instances seen in training, on board textures never seen (instance level)
//   test_instance  object instances never seen in training (category level)
// Sequence paths are relative to the split file's folder. `keypose synth corpus` writes one;
// `keypose train --split` and `keypose eval --split` read it.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace kp::tod {

struct Split {
  std::filesystem::path root;                                 // the folder the paths are relative to
  std::map<std::string, std::vector<std::string>> sets;       // "train", "val", "test_texture", "test_instance"
  std::map<std::string, std::vector<int>> textures;           // "train", "val", "test": texture ids
  std::map<std::string, std::vector<std::string>> instances;  // "train", "heldout": "<object>_<i>"
  std::string protocol;                                       // one line saying what is held out
};

// The set names a split file may hold, in the order they are listed.
const std::vector<std::string>& split_set_names();

Split read_split(const std::filesystem::path& file);
void write_split(const std::filesystem::path& file, const Split& split);
// The folders of set `name`; throws naming the file and the sets it has for an unknown or empty set.
std::vector<std::filesystem::path> split_set(const Split& split, const std::string& name, const std::string& file);

}  // namespace kp::tod
