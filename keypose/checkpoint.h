// A trained model on disk, a folder:
//   model.safetensors      weights and batch-norm running statistics, by layer name
//   optimizer.safetensors  Adam's moments ("m.<name>", "v.<name>") and step count (metadata)
//   model.json             format version, training step, the model spec, the model camera,
//                          the number of keypoints and the full training config (YAML)
// The weights load in PyTorch or NumPy with the safetensors package; model.json says how to
// build the network around them. The files are saved as one unit (core/file_set.h): a save
// killed at any moment, or failing on a full disk, leaves the previous checkpoint whole.
#pragma once

#include <filesystem>
#include <map>
#include <memory>

#include "keypose/model.h"

namespace kp {

struct Checkpoint {
  std::int64_t step = 0;
  TrainConfig config;
  ModelSpec spec;
};

// `extra_files` (name -> contents) join the same unit: a summary that must match the weights.
void save_checkpoint(const std::filesystem::path& dir, const KeypointNetwork& model, const Adam* adam,
                     const Checkpoint& info, const std::map<std::string, std::string>& extra_files = {});
// Where to read a checkpoint's file from (its staged copy after a save killed mid-commit).
std::filesystem::path checkpoint_file(const std::filesystem::path& dir, const std::string& name);

// Reads model.json (and checks the folder holds a checkpoint).
Checkpoint read_checkpoint_info(const std::filesystem::path& dir);

// Copies the stored weights into `model`; throws kp::Error naming the first tensor whose name or
// shape does not match (a checkpoint of another config), or a corrupt file.
void load_weights(const std::filesystem::path& dir, KeypointNetwork& model);
// Restores Adam's moments and step count.
void load_optimizer(const std::filesystem::path& dir, const KeypointNetwork& model, Adam& adam);

struct LoadedModel {
  Checkpoint info;
  std::unique_ptr<KeypointNetwork> model;  // the network model.json's spec names
};
LoadedModel load_model(Context& ctx, const std::filesystem::path& dir);
// The model as KeyPose's stereo network, for what only it has (the finder, the familiarity check,
// the ONNX export: `what` names it in the error for the RGB-D baseline).
KeyPoseModel& keypose_network(KeypointNetwork& model, const std::string& what);

}  // namespace kp
