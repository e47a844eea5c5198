// The network's shape as training and checkpoints fix it (model.json's "spec"): KeyPose's
// (keypose/model.h) or the RGB-D baseline's (keypose/densefusion.h).
#pragma once

#include <string>
#include <vector>

#include "keypose/data/config.h"

namespace kp {

enum class Fusion { early, late, mono };
const char* fusion_name(Fusion f);

struct ModelSpec {
  int num_kp = 2;
  int channels = 48;
  std::vector<int> dilations;
  bool regression = true;
  Fusion fusion = Fusion::early;
  float bn_momentum = 0.999f, bn_eps = 1e-8f;
  bool bn_scale = false;
  int crop_width = 180, crop_height = 120, crop_offset = 30;
  int head_channels = 64;
  float head_init = 1;  // scale of the output convolutions' initial weights (training from scratch only)
  // The finder's head (loss_find > 0): a 3x3 convolution of the trunk's features (batch norm,
  // leaky ReLU), then one to a map that peaks at the object's centre or marks its pixels
  // (find_mask; keypose/find.h); integral heads only.
  bool find_head = false;
  // What the finder's map marks: the object's pixels (find_target: mask), else a peak at its centre.
  bool find_mask = false;
  // The RGB-D baseline instead of KeyPose (network: densefusion; keypose/densefusion.h): its
  // colour network is a trunk like KeyPose's (channels, dilations, batch norm) on the left crop.
  bool densefusion = false;
  int num_points = 500, global_features = 1024;
};

ModelSpec model_spec(const TrainConfig& config, int num_kp);
// "keypose" or "densefusion", as model_params.network names it.
inline const char* network_name(const ModelSpec& s) {
  return ModelConfig::network_name(s.densefusion ? ModelConfig::Network::densefusion : ModelConfig::Network::keypose);
}

}  // namespace kp
