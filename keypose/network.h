// What training, evaluation and prediction need of a keypoint network: KeyPose's stereo network
// (keypose/model.h) or the paper's RGB-D baseline (keypose/densefusion.h), chosen by the spec
// (model_params.network). Both predict KeyPose's normalised crop (u, v, d), so the losses,
// metrics and predictions are one code path.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "engine/collective.h"
#include "engine/optim.h"
#include "keypose/conv_bn.h"
#include "keypose/model_spec.h"

namespace kp {

struct PointInputs;

struct NetworkOutput {
  Var uvd;   // [n, K, 3] normalised (keypose/model.h)
  Var prob;  // [n, K, H, W] the integral head's left-image probabilities; null otherwise
  Var find;  // [n, 1, H, W] the finder's map (training a model with the finder's head); else null
  // With `layer_means` asked for (KeyPose): each trunk layer's output averaged over the crop, [n, C]
  // per layer, what the familiarity check compares.
  std::vector<Var> layer_means;
};

struct NetworkInput {
  Var images;                           // [n, 6, H, W]: left RGB then right RGB, normalised
  const PointInputs* points = nullptr;  // the crops' depth points: what a network that reads depth needs
};

class KeypointNetwork {
 public:
  virtual ~KeypointNetwork() = default;
  virtual const ModelSpec& spec() const = 0;
  // Inference (training false) on a disabled tape may take a faster path with the same values.
  virtual NetworkOutput forward(Tape& tape, const NetworkInput& input, bool training) = 0;
  // Starts the outputs at the mean target, mean_uvd [K * 3] normalised, where the network has a
  // bias for it (KeyPose); the RGB-D baseline's votes start at its points instead.
  virtual void init_output_bias(const std::vector<float>& mean_uvd) = 0;
  // Training batch norms take their statistics over all ranks of `group` (null: this rank's alone).
  virtual void sync_batch_norm(Collective* group) = 0;
  // Every layer, in the order of its parameters and state.
  virtual std::vector<const ConvBn*> layers() const = 0;
  // Trainable tensors of the layers; conv kernels get `kernel_decay`.
  std::vector<Parameter> parameters(float kernel_decay) const;
  // Every tensor of the layers by name, running statistics included (what a checkpoint stores).
  std::vector<std::pair<std::string, Tensor>> state() const;
  virtual std::vector<LayerInfo> summary(std::int64_t n) const = 0;
  // Times the convolution variants of every layer at batch n (and with `training` the backward
  // kernels) and keeps the fastest in the context's tuning cache; returns the shapes newly tuned.
  virtual int tune(Context& ctx, std::int64_t n, bool training,
                   const std::function<void(int done, int layers, int tuned)>& after_layer = {}) const = 0;
};

// The network the spec names, its weights drawn from `seed`.
std::unique_ptr<KeypointNetwork> make_network(Context& ctx, const ModelSpec& spec, std::uint64_t seed);

}  // namespace kp
