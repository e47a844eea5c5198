// The KeyPose network (Liu et al., CVPR 2020) on the engine: a trunk of dilated 3x3 convolutions,
// each followed by batch norm and leaky ReLU 0.1, and one of two heads:
//  - regression: 1x1 conv 64 -> BN -> LReLU -> 1x1 64 -> BN -> LReLU -> 1x1 to 3K (with bias)
//    -> spatial mean;
//  - integral: 3x3 conv to K maps -> spatial softmax -> expected (u, v); 3x3 conv to K disparity
//    maps -> their expectation under the same probabilities.
// Fusion: early (left and right stacked as 6 input channels, the paper's model), late (one trunk
// run on each image, u and v per image, disparity from the u difference), mono (left image only).
//
// The network predicts normalised keypoints: u_n = 2u/W - 1, v_n = 2v/H - 1 (crop pixels),
// d_n = d/W (disparity in model-camera pixels), so the reference's loss scaling (u by 2/W, v by
// 2/H, d by 1/W) is plain squared error in these units.
#pragma once

#include <functional>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "engine/layers.h"
#include "engine/ops/window.h"
#include "keypose/conv_bn.h"
#include "keypose/model_spec.h"
#include "keypose/network.h"

namespace kp {

class KeyPoseModel final : public KeypointNetwork {
 public:
  KeyPoseModel(Context& ctx, const ModelSpec& spec, std::uint64_t seed);

  using Output = NetworkOutput;  // late fusion's layer means: the left image's trunk
  // images [n, 6, H, W]: left RGB then right RGB, normalised. Inference (training false) on a
  // disabled tape takes the fused path: batch norm folded into each convolution.
  Output forward(Tape& tape, const Var& images, bool training, bool layer_means = false);
  NetworkOutput forward(Tape& tape, const NetworkInput& input, bool training) override {
    return forward(tape, input.images, training);
  }

  // The finder's map over a whole image, for images [n, 6, H, W] of any size (left RGB then the
  // right image moved `crop_offset` px, as in a crop): the network is convolutional, so each
  // pixel's value is the one a crop around it would give (but near the crop's borders). Only the
  // window `where` of it is given ([n, 1, where.h, where.w]: where a crop can be centred), the
  // layers run on the windows the later ones read (search_windows), with the same values as the
  // whole image's pass there. What the finder (keypose/find.h) searches. Models with the
  // finder's head only; late fusion: the left image's.
  Var search_map(Tape& tape, const Var& images, const ops::Window& where);
  // The window of its input each convolution of the search runs on (the trunk's layers, then the
  // finder's head) for the map's window `where` of an h x w image, and last `where` itself: what
  // the later layers read, where that is well under what the layer before gives.
  std::vector<ops::Window> search_windows(std::int64_t h, std::int64_t w, const ops::Window& where) const;

  const ModelSpec& spec() const override { return spec_; }
  // Starts the output biases at the mean target, mean_uvd [K * 3] normalised (u, v, d per
  // keypoint): the network then begins as the predict-the-mean baseline and learns the rest.
  // Sets what the head has a bias for: all of u, v, d (regression), the disparity maps
  // (integral), u and v (late-fusion regression).
  void init_output_bias(const std::vector<float>& mean_uvd) override;
  // Training batch norms take their statistics over all ranks of `group` (null: this rank's
  // batch alone); see ops::BatchNormArgs::sync.
  void sync_batch_norm(Collective* group) override;
  // Every layer: the trunk's, the head's, the finder's.
  std::vector<const ConvBn*> layers() const override;
  // The layer table for a batch of n.
  std::vector<LayerInfo> summary(std::int64_t n) const override;
  // Times the convolution variants for every layer of this model at batch n (inference, and with
  // `training` the backward kernels too) and keeps the fastest in the context's tuning cache.
  // Returns the number of shapes newly tuned. `after_layer(done, layers, tuned)` is called after
  // each layer (tuned: shapes timed so far), so a caller can show progress of a long first tuning.
  int tune(Context& ctx, std::int64_t n, bool training,
           const std::function<void(int done, int layers, int tuned)>& after_layer = {}) const override;
  // The same for the search's shapes (the layers of search_map on an h x w image, inference).
  int tune_search(Context& ctx, std::int64_t n, std::int64_t h, std::int64_t w, const ops::Window& where) const;

  // One convolution (with its batch norm and leaky ReLU 0.1, or an output conv with a bias), for
  // exporters (keypose export-onnx): the network is the trunk's layers in order, then the head's.
  struct LayerView {
    std::string name;  // "trunk.3", "head.prob"
    int dilation = 1;
    const Tensor* weight = nullptr;  // [cout, cin, k, k]
    const Tensor* bias = nullptr;    // output convs only
    // Batch norm (null on output convs; gamma also null without bn_scale, i.e. 1).
    const Tensor *gamma = nullptr, *beta = nullptr, *running_mean = nullptr, *running_var = nullptr;
  };
  std::vector<LayerView> trunk_layers() const { return views(trunk_); }
  std::vector<LayerView> head_layers() const { return views(head_); }  // without the finder's head

 private:
  Var block(Tape& tape, ConvBn& l, const Var& x, bool training) const;
  Var trunk(Tape& tape, const Var& x, bool training, std::vector<Var>* layer_means = nullptr);
  // The integral head's probability logits and disparity map, [n, 2K, h, w], as one convolution.
  Var integral_maps(Tape& tape, const Var& features) const;
  // One image's head outputs: uv_n [n*K, 2, 1, 1] and (early/mono) d_n [n*K, 1, 1, 1], prob.
  struct HeadOut {
    Var uv, d, prob, logits;
  };
  HeadOut head(Tape& tape, const Var& features, bool training);
  static std::vector<LayerView> views(const std::vector<ConvBn>& layers);

  ModelSpec spec_;
  std::vector<ConvBn> trunk_, head_;
  std::vector<ConvBn> find_;  // the finder's head, beside the keypoints' (spec_.find_head): empty without
  Var find_map(Tape& tape, const Var& features, bool training);
};

}  // namespace kp
