// A trained model on disk, a folder:
//   model.safetensors      weights and batch-norm running statistics, by layer name
//   optimizer.safetensors  Adam's moments ("m.<name>", "v.<name>") and step count (metadata)
//   model.json             format version, training step, the model spec, the model camera,
//                          the number of keypoints and the full training config (YAML)
// The weights load in PyTorch or NumPy with the safetensors package; model.json says how to
// build the network around them. Files are written to temporaries and renamed, model.json
// last, so an interrupted save leaves the previous checkpoint readable.
#pragma once

#include <filesystem>
#include <memory>

#include "keypose/model.h"

namespace kp {

struct Checkpoint {
  std::int64_t step = 0;
  TrainConfig config;
  ModelSpec spec;
};

void save_checkpoint(const std::filesystem::path& dir, const KeyPoseModel& model, const Adam* adam,
                     const Checkpoint& info);

// Reads model.json (and checks the folder holds a checkpoint).
Checkpoint read_checkpoint_info(const std::filesystem::path& dir);

// Copies the stored weights into `model`; throws kp::Error naming the first tensor whose name or
// shape does not match (a checkpoint of another config), or a corrupt file.
void load_weights(const std::filesystem::path& dir, KeyPoseModel& model);
// Restores Adam's moments and step count.
void load_optimizer(const std::filesystem::path& dir, const KeyPoseModel& model, Adam& adam);

struct LoadedModel {
  Checkpoint info;
  std::unique_ptr<KeyPoseModel> model;
};
LoadedModel load_model(Context& ctx, const std::filesystem::path& dir);

}  // namespace kp
