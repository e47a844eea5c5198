#include "keypose/densefusion.h"

#include <random>

#include "core/error.h"
#include "engine/ops/conv2d_tune.h"

namespace kp {

namespace {
constexpr float kOffsetUnit = 0.1f;    // m: the offsets' output scale
constexpr float kGeometryUnit = 0.1f;  // m: the PointNet's input unit

// DenseFusion's widths at G = 1024.
std::int64_t width(const ModelSpec& s, std::int64_t at1024) {
  return std::max<std::int64_t>(1, at1024 * s.global_features / 1024);
}

void put(std::vector<float>& out, const Eigen::Matrix4d& m) {
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) out.push_back(static_cast<float>(m(i, j)));
}
}  // namespace

PointInputs upload_points(Context& ctx, const tod::HostBatch& b) {
  KP_REQUIRE(b.num_points > 0, "densefusion: the batch has no depth points (a config without network: densefusion?)");
  const std::int64_t n = b.size, p = b.num_points, k = b.num_kp;
  KP_REQUIRE(n >= 1 && static_cast<std::int64_t>(b.points.size()) >= n * p * 3 &&
                 static_cast<std::int64_t>(b.point_pixels.size()) >= n * p &&
                 static_cast<std::int64_t>(b.crop_to_camera.size()) >= n * 16,
             "densefusion: a batch of ", n, " samples of ", p, " points holds ", b.points.size() / 3, " points, ",
             b.point_pixels.size(), " pixels and ", b.crop_to_camera.size() / 16, " crop matrices");
  std::vector<float> geometry(static_cast<std::size_t>(n * 3 * p)), tiled(static_cast<std::size_t>(n * 3 * k * p));
  std::vector<float> to_uv, to_d;
  for (std::int64_t s = 0; s < n; ++s) {
    const float* pts = b.points.data() + s * p * 3;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::int64_t i = 0; i < p; ++i) mean += Eigen::Vector3d(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]);
    mean /= static_cast<double>(p);
    for (std::int64_t c = 0; c < 3; ++c)
      for (std::int64_t i = 0; i < p; ++i) {
        const float v = pts[3 * i + c];
        geometry[static_cast<std::size_t>((s * 3 + c) * p + i)] = static_cast<float>((v - mean[c]) / kGeometryUnit);
        for (std::int64_t j = 0; j < k; ++j) tiled[static_cast<std::size_t>(((s * k + j) * 3 + c) * p + i)] = v;
      }
    // The crop's Q inverted: camera point -> (u, v, d, 1) up to the factor Z; then KeyPose's
    // normalisation u_n = 2u/W - 1, v_n = 2v/H - 1, d_n = d/W.
    Eigen::Matrix4d q;
    for (int i = 0; i < 16; ++i) q(i / 4, i % 4) = b.crop_to_camera[static_cast<std::size_t>(s * 16 + i)];
    const Eigen::Matrix4d m = q.inverse();
    const double w = b.width, h = b.height;
    Eigen::Matrix4d uv = Eigen::Matrix4d::Zero(), d = Eigen::Matrix4d::Zero();
    uv.row(0) = 2 / w * m.row(0) - m.row(3);
    uv.row(1) = 2 / h * m.row(1) - m.row(3);
    uv.row(3) = m.row(3);
    d.row(0) = d.row(1) = m.row(2) / w;
    d.row(3) = m.row(3);
    put(to_uv, uv);
    put(to_d, d);
  }
  PointInputs in;
  in.geometry = Tensor::from(ctx, {n, 3, 1, p}, geometry);
  in.tiled = Tensor::from(ctx, {n, 3 * k, 1, p}, tiled);
  // (A batch cut short keeps its full buffers: the first n samples'.)
  in.pixels = Tensor::from_ints(ctx, {n, p}, std::span<const std::int32_t>(b.point_pixels.data(), n * p));
  in.to_uv = Tensor::from(ctx, {n, 1, 4, 4}, to_uv);
  in.to_d = Tensor::from(ctx, {n, 1, 4, 4}, to_d);
  return in;
}

std::optional<PointInputs> upload_points_if_any(Context& ctx, const tod::HostBatch& b) {
  if (b.num_points == 0) return std::nullopt;
  return upload_points(ctx, b);
}

DenseFusionModel::DenseFusionModel(Context& ctx, const ModelSpec& spec, std::uint64_t seed) : spec_(spec) {
  KP_REQUIRE(spec.densefusion, "densefusion: the spec is KeyPose's (network: keypose)");
  KP_REQUIRE(!spec.dilations.empty() && spec.channels >= 1 && spec.global_features >= 32,
             "densefusion: needs a colour trunk of one layer or more and global_features of 32 or more");
  std::mt19937 rng(static_cast<std::uint32_t>(seed));
  std::int64_t cin = 3;
  for (std::size_t i = 0; i < spec.dilations.size(); ++i) {
    const std::string name = "colour." + std::to_string(i);
    colour_.push_back(
        {name, nn::Conv2d(ctx, name + ".conv", cin, spec.channels, 3, spec.dilations[i], false, rng),
         nn::BatchNorm2d(ctx, name + ".bn", spec.channels, spec.bn_scale, spec.bn_momentum, spec.bn_eps)});
    cin = spec.channels;
  }
  const std::int64_t e = spec.global_features / 32;
  auto point_layer = [&](const std::string& name, std::int64_t in, std::int64_t out) {
    return ConvBn{name, nn::Conv2d(ctx, name + ".conv", in, out, 1, 1, true, rng), std::nullopt};
  };
  colour_.push_back(point_layer("colour.embed", spec.channels, e));
  const std::int64_t w64 = width(spec, 64), w128 = width(spec, 128), w512 = width(spec, 512), w1024 = width(spec, 1024);
  const std::int64_t w640 = width(spec, 640), w256 = width(spec, 256);
  const struct {
    const char* name;
    std::int64_t in, out;
  } plan[kPointLayers] = {{"points.geo1", 3, w64},
                          {"points.geo2", w64, w128},
                          {"points.emb1", e, w64},
                          {"points.emb2", w64, w128},
                          {"points.fuse1", 2 * w128, w512},
                          {"points.fuse2", w512, w1024},
                          {"points.head1", 2 * w64 + 2 * w128 + w1024, w640},
                          {"points.head2", w640, w256},
                          {"points.head3", w256, w128},
                          {"points.out", w128, 4 * spec.num_kp}};
  for (const auto& l : plan) points_.push_back(point_layer(l.name, l.in, l.out));
  // Small output weights: the first votes are the points themselves, equally weighed.
  if (spec.head_init != 1) scale_kernel(points_[out], spec.head_init);
}

Var DenseFusionModel::conv_bn(Tape& tape, ConvBn& l, const Var& x, bool training) const {
  const StreamScope scope(x->value.ctx().stream(), l.name);
  Var y = l.conv.forward(tape, x);
  return l.bn ? l.bn->forward_leaky_relu_inplace(tape, y, training, 0.1f) : fn::leaky_relu(tape, y, 0.0f);
}

Var DenseFusionModel::conv_relu(Tape& tape, PointLayer l, const Var& x) const {
  const ConvBn& layer = points_[l];
  const StreamScope scope(x->value.ctx().stream(), layer.name);
  return fn::leaky_relu(tape, layer.conv.forward(tape, x), 0.0f);
}

DenseFusionModel::Output DenseFusionModel::forward(Tape& tape, const Var& images, const PointInputs& pts,
                                                   bool training) {
  const Tensor& im = images->value;
  KP_REQUIRE(
      im.shape().rank() == 4 && im.dim(1) == 6 && im.dim(2) == spec_.crop_height && im.dim(3) == spec_.crop_width,
      "densefusion: input of shape ", im.shape().str(), "; this model takes [n, 6, ", spec_.crop_height, ", ",
      spec_.crop_width, "]");
  const std::int64_t n = im.dim(0), k = spec_.num_kp, p = pts.pixels.dim(1);
  KP_REQUIRE(pts.geometry.dim(0) == n && pts.tiled.dim(1) == 3 * k, "densefusion: points for ", pts.geometry.dim(0),
             " samples of ", pts.tiled.dim(1) / 3, " keypoints; the batch has ", n, " of ", k);
  Var colour = fn::slice_channels(tape, images, 0, 3);
  for (auto& l : colour_) colour = conv_bn(tape, l, colour, training);
  const Var embedding = fn::gather_pixels(tape, colour, pts.pixels);  // [n, E, 1, P]
  const Var geometry = make_var(pts.geometry);
  const Var g1 = conv_relu(tape, geo1, geometry), e1 = conv_relu(tape, emb1, embedding);
  const Var g2 = conv_relu(tape, geo2, g1), e2 = conv_relu(tape, emb2, e1);
  const Var f = conv_relu(tape, fuse2, conv_relu(tape, fuse1, fn::concat_channels(tape, {g2, e2})));
  const std::int64_t gw = f->value.dim(1);
  const Var global =
      fn::reshape(tape, fn::tile(tape, fn::reshape(tape, fn::spatial_mean(tape, f), {n * gw, 1}), p), {n, gw, 1, p});
  const Var per_point = fn::concat_channels(tape, {g1, e1, g2, e2, global});
  const Var h = conv_relu(tape, head3, conv_relu(tape, head2, conv_relu(tape, head1, per_point)));
  const Var votes_and_confidences = points_[out].conv.forward(tape, h);  // [n, 4K, 1, P]
  const Var offsets = fn::scale(tape, fn::slice_channels(tape, votes_and_confidences, 0, 3 * k), kOffsetUnit);
  const Var weights =
      fn::spatial_softmax(tape, fn::slice_channels(tape, votes_and_confidences, 3 * k, k));  // over the points
  const Var weights3 = fn::reshape(tape, fn::tile(tape, fn::reshape(tape, weights, {n * k, p}), 3), {n, 3 * k, 1, p});
  const Var votes = fn::add(tape, offsets, make_var(pts.tiled));
  Output o;
  o.xyz = fn::reshape(tape, fn::expect_map(tape, weights3, votes), {n, k, 3});
  const Var uv = fn::reshape(tape, fn::project_points(tape, pts.to_uv, o.xyz), {n * k, 2, 1, 1});
  const Var dd = fn::reshape(tape, fn::project_points(tape, pts.to_d, o.xyz), {n * k, 2, 1, 1});
  o.uvd = fn::reshape(tape, fn::concat_channels(tape, {uv, fn::slice_channels(tape, dd, 0, 1)}), {n, k, 3});
  return o;
}

NetworkOutput DenseFusionModel::forward(Tape& tape, const NetworkInput& in, bool training) {
  KP_REQUIRE(in.points, "densefusion: no depth points given; this network reads the crop's registered depth");
  NetworkOutput out;
  out.uvd = forward(tape, in.images, *in.points, training).uvd;
  return out;
}

std::vector<LayerInfo> DenseFusionModel::summary(std::int64_t n) const {
  const std::int64_t h = spec_.crop_height, w = spec_.crop_width, p = spec_.num_points, k = spec_.num_kp;
  std::vector<LayerInfo> rows{{"input (left crop)", Shape{n, 3, h, w}, 0, 0},
                              {"input points", Shape{n, 3, 1, p}, 0, 0}};
  auto add = [&](const ConvBn& l, const Shape& out) { rows.push_back(layer_info(l, l.name, out)); };
  for (const auto& l : colour_) add(l, {n, l.conv.weight->value.dim(0), h, w});
  rows.push_back(
      {"colour.gather (at the points' pixels)", Shape{n, colour_.back().conv.weight->value.dim(0), 1, p}, 0, 0});
  for (const auto& l : points_) {
    add(l, {n, l.conv.weight->value.dim(0), 1, p});
    if (&l == &points_[fuse2])
      rows.push_back({"points.global (mean over the points)", Shape{n, l.conv.weight->value.dim(0)}, 0, 0});
  }
  rows.push_back({"votes (softmax over the points)", Shape{n, k, 3}, 0, 0});
  rows.push_back({"output uvd", Shape{n, k, 3}, 0, 0});
  return rows;
}

int DenseFusionModel::tune(Context& ctx, std::int64_t n, bool training,
                           const std::function<void(int done, int layers, int tuned)>& after_layer) const {
  const int count = static_cast<int>(colour_.size() + points_.size());
  int tuned = 0, done = 0;
  for (const ConvBn* l : layers()) {
    const bool point = done >= static_cast<int>(colour_.size());  // [n, C, 1, P] after the colour trunk's maps
    const Shape x{n, l->conv.weight->value.dim(1), point ? 1 : spec_.crop_height,
                  point ? spec_.num_points : spec_.crop_width};
    tuned += static_cast<int>(
        ops::tune_conv2d(ctx, x, l->conv.weight->value.shape(), l->conv.dilation, l->bn.has_value(), training).size());
    if (after_layer) after_layer(++done, count, tuned);
  }
  return tuned;
}

void DenseFusionModel::sync_batch_norm(Collective* group) {
  for (auto& l : colour_)
    if (l.bn) l.bn->state.sync = group;
}

std::vector<const ConvBn*> DenseFusionModel::layers() const {
  std::vector<const ConvBn*> all;
  for (const auto* group : {&colour_, &points_})
    for (const auto& l : *group) all.push_back(&l);
  return all;
}

}  // namespace kp
