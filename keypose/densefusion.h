// The paper's RGB-D baseline (Wang et al., "DenseFusion", CVPR 2019, as the KeyPose paper's
// supplement adapts it): no segmentation, the points of the registered depth inside the same crop
// KeyPose sees, 3D keypoints instead of a 6D pose, and the permutation loss. Per point:
//  - colour: a trunk like KeyPose's (3x3 dilated convolutions, batch norm, leaky ReLU) on the left
//    crop, a 1x1 convolution to E = G/32 embedding channels, gathered at the point's pixel;
//  - geometry: the point (centred on the crop's points, in units of 10 cm) through a PointNet;
//  - dense fusion, DenseFusion's PoseNet with every width scaled by G/1024 (G = global_features):
//    geometry 3 -> 64 -> 128 and colour E -> 64 -> 128, each stage's pair concatenated; the second
//    pair through 512 -> 1024 and averaged over the points into a global feature, repeated at every
//    point beside both pairs (1408 channels), then 640 -> 256 -> 128 -> 4K (ReLU, no batch norm:
//    DenseFusion's point layers have none);
//  - per point and keypoint an offset (metres, x 0.1) from the point and a confidence; keypoint k
//    is the confidence-weighted mean (softmax over the points) of the points plus their offsets
//    (DenseFusion's per-point votes, weighed by their confidences, made differentiable).
// The camera-frame keypoints are then expressed as KeyPose's normalised crop (u, v, d), so that
// the same loss, evaluation and prediction apply to both networks: the comparison differs in the
// network and its input only.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "keypose/conv_bn.h"
#include "keypose/data/batch.h"
#include "keypose/network.h"

namespace kp {

// A batch's points as the network takes them (uploaded on the context's stream).
struct PointInputs {
  Tensor geometry;     // [n, 3, 1, P]: (point - the crop's mean point) / 0.1 m
  Tensor tiled;        // [n, 3K, 1, P]: each point's (x, y, z) once per keypoint
  Tensor pixels;       // [n, P] int32: crop pixel
  Tensor to_uv, to_d;  // [n, 1, 4, 4]: camera point -> homogeneous normalised (u, v) and (d, d)
};
PointInputs upload_points(Context& ctx, const tod::HostBatch& batch);
// The batch's points when it has them (a network that reads depth), else none; and a network's
// input of images with them.
std::optional<PointInputs> upload_points_if_any(Context& ctx, const tod::HostBatch& batch);
inline NetworkInput network_input(const Var& images, const std::optional<PointInputs>& points) {
  return {images, points ? &*points : nullptr};
}

class DenseFusionModel final : public KeypointNetwork {
 public:
  DenseFusionModel(Context& ctx, const ModelSpec& spec, std::uint64_t seed);

  // images [n, 6, H, W] (the left crop is used), the batch's points: uvd [n, K, 3] normalised as
  // KeyPose's, and xyz [n, K, 3] camera-frame metres.
  struct Output {
    Var uvd, xyz;
  };
  Output forward(Tape& tape, const Var& images, const PointInputs& points, bool training);
  NetworkOutput forward(Tape& tape, const NetworkInput& input, bool training) override;

  const ModelSpec& spec() const override { return spec_; }
  void init_output_bias(const std::vector<float>&) override {}  // the votes start at the points
  void sync_batch_norm(Collective* group) override;
  std::vector<const ConvBn*> layers() const override;  // the colour trunk's, then the point layers
  std::vector<LayerInfo> summary(std::int64_t n) const override;
  int tune(Context& ctx, std::int64_t n, bool training,
           const std::function<void(int done, int layers, int tuned)>& after_layer = {}) const override;

 private:
  // The point layers, in order (1x1 convolutions with a bias).
  enum PointLayer { geo1, geo2, emb1, emb2, fuse1, fuse2, head1, head2, head3, out, kPointLayers };
  Var conv_bn(Tape& tape, ConvBn& l, const Var& x, bool training) const;
  Var conv_relu(Tape& tape, PointLayer l, const Var& x) const;

  ModelSpec spec_;
  std::vector<ConvBn> colour_;  // the trunk (with batch norm), then the embedding (1x1, ReLU)
  std::vector<ConvBn> points_;  // by PointLayer
};

}  // namespace kp
