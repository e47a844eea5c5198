#include "keypose/model.h"

#include <random>

#include "core/error.h"
#include "engine/ops/batchnorm.h"
#include "engine/ops/conv2d.h"
#include "engine/ops/conv2d_tune.h"

namespace kp {

namespace {
constexpr int kFindHiddenDilation = 2;  // the finder's first layer: a little more context than the trunk's last
}  // namespace

const char* fusion_name(Fusion f) { return f == Fusion::early ? "early" : f == Fusion::late ? "late" : "mono"; }

ModelSpec model_spec(const TrainConfig& c, int num_kp) {
  KP_REQUIRE(num_kp >= 1, "model: the number of keypoints must be positive, got ", num_kp);
  const ModelConfig& m = c.model;
  ModelSpec s;
  s.num_kp = num_kp;
  s.channels = m.num_filters;
  s.dilations = trunk_dilations(m);
  s.regression = m.use_regress;
  s.fusion = !m.use_stereo ? Fusion::mono : m.late_fusion ? Fusion::late : Fusion::early;
  s.bn_momentum = static_cast<float>(m.bn_momentum);
  s.bn_eps = static_cast<float>(m.bn_eps);
  s.bn_scale = m.bn_scale;
  s.crop_width = m.crop_width;
  s.crop_height = m.crop_height;
  s.crop_offset = m.crop_offset;
  s.head_init = static_cast<float>(m.head_init);
  s.find_head = m.loss_find > 0;
  s.find_mask = m.trains_find_mask();
  s.densefusion = m.network == ModelConfig::Network::densefusion;
  s.num_points = m.num_points;
  s.global_features = m.global_features;
  return s;
}

KeyPoseModel::KeyPoseModel(Context& ctx, const ModelSpec& spec, std::uint64_t seed) : spec_(spec) {
  KP_REQUIRE(!spec.densefusion, "model: the spec is the RGB-D baseline's (network: densefusion), not KeyPose's");
  KP_REQUIRE(!spec.dilations.empty() && spec.channels >= 1, "model: needs at least one trunk layer and one channel");
  std::mt19937 rng(static_cast<std::uint32_t>(seed));
  auto conv_bn = [&](const std::string& name, std::int64_t cin, std::int64_t cout, int k, int d) {
    return ConvBn{name, nn::Conv2d(ctx, name + ".conv", cin, cout, k, d, false, rng),
                  nn::BatchNorm2d(ctx, name + ".bn", cout, spec.bn_scale, spec.bn_momentum, spec.bn_eps)};
  };
  auto out_conv = [&](const std::string& name, std::int64_t cin, std::int64_t cout, int k) {
    ConvBn c{name, nn::Conv2d(ctx, name + ".conv", cin, cout, k, 1, true, rng), std::nullopt};
    // Small output weights: the first predictions are the mean target the bias holds.
    if (spec.head_init != 1) scale_kernel(c, spec.head_init);
    return c;
  };
  std::int64_t cin = spec.fusion == Fusion::early ? 6 : 3;
  for (std::size_t i = 0; i < spec.dilations.size(); ++i) {
    trunk_.push_back(conv_bn("trunk." + std::to_string(i), cin, spec.channels, 3, spec.dilations[i]));
    cin = spec.channels;
  }
  const std::int64_t k = spec.num_kp;
  if (spec.regression) {
    head_.push_back(conv_bn("head.fc1", spec.channels, spec.head_channels, 1, 1));
    head_.push_back(conv_bn("head.fc2", spec.head_channels, spec.head_channels, 1, 1));
    head_.push_back(out_conv("head.out", spec.head_channels, (spec.fusion == Fusion::late ? 2 : 3) * k, 1));
  } else {
    head_.push_back(out_conv("head.prob", spec.channels, k, 3));
    if (spec.fusion != Fusion::late) head_.push_back(out_conv("head.disp", spec.channels, k, 3));
  }
  KP_REQUIRE(!spec.find_head || !spec.regression,
             "model: the finder's head (loss_find) is for the integral head; this model has the regression head");
  if (spec.find_head) {
    find_.push_back(conv_bn("head.find.1", spec.channels, spec.channels, 3, kFindHiddenDilation));
    find_.push_back(out_conv("head.find.2", spec.channels, 1, 3));
  }
}

std::vector<const ConvBn*> KeyPoseModel::layers() const {
  std::vector<const ConvBn*> all;
  for (const auto* group : {&trunk_, &head_})
    for (const auto& l : *group) all.push_back(&l);
  for (const auto& l : find_) all.push_back(&l);
  return all;
}

Var KeyPoseModel::block(Tape& tape, ConvBn& l, const Var& x, bool training) const {
  const StreamScope scope(x->value.ctx().stream(), l.name);
  if (l.bn && !training && !tape.enabled()) {
    // Inference: the batch norm folded into the convolution, the activation in its epilogue:
    // one dispatch per layer.
    const ops::FoldedBatchNorm f = ops::batch_norm_fold(fn::batch_norm_args(l.bn->gamma, l.bn->beta, l.bn->state));
    return make_var(ops::conv2d_fused(x->value, l.conv.weight->value, l.conv.bias ? l.conv.bias->value : Tensor(),
                                      l.conv.dilation, {f.scale, f.shift, 0.1f}));
  }
  Var y = l.conv.forward(tape, x);
  if (!l.bn) return y;
  // The convolution output has no other use: batch norm and activation overwrite it, and the
  // backward recovers it from the result (training memory: one tensor per layer).
  return l.bn->forward_leaky_relu_inplace(tape, y, training, 0.1f);
}

Var KeyPoseModel::trunk(Tape& tape, const Var& x, bool training, std::vector<Var>* layer_means) {
  Var y = x;
  for (auto& l : trunk_) {
    y = block(tape, l, y, training);
    if (layer_means) layer_means->push_back(fn::spatial_mean(tape, y));
  }
  return y;
}

KeyPoseModel::HeadOut KeyPoseModel::head(Tape& tape, const Var& f, bool training) {
  const std::int64_t n = f->value.dim(0), k = spec_.num_kp;
  HeadOut h;
  if (spec_.regression) {
    Var y = f;
    for (auto& l : head_) y = block(tape, l, y, training);
    // [n, 3K] (or 2K): per keypoint u, v (, d), already normalised.
    Var mean = fn::spatial_mean(tape, y);
    const std::int64_t per = spec_.fusion == Fusion::late ? 2 : 3;
    Var kp = fn::reshape(tape, mean, {n * k, per, 1, 1});
    h.uv = fn::slice_channels(tape, kp, 0, 2);
    if (per == 3) h.d = fn::slice_channels(tape, kp, 2, 1);
    return h;
  }
  Var maps = head_.size() > 1 ? integral_maps(tape, f) : Var();
  h.logits = maps ? fn::slice_channels(tape, maps, 0, k) : block(tape, head_[0], f, training);
  h.prob = fn::spatial_softmax(tape, h.logits);
  const float w = static_cast<float>(spec_.crop_width), hh = static_cast<float>(spec_.crop_height);
  h.uv = fn::channel_affine(tape, fn::reshape(tape, fn::expect_grid(tape, h.prob), {n * k, 2, 1, 1}), {2 / w, 2 / hh},
                            {-1, -1});
  if (maps)
    h.d = fn::reshape(tape, fn::expect_map(tape, h.prob, fn::slice_channels(tape, maps, k, k)), {n * k, 1, 1, 1});
  return h;
}

Var KeyPoseModel::find_map(Tape& tape, const Var& features, bool training) {
  Var y = features;
  for (auto& l : find_) y = block(tape, l, y, training);
  return y;
}

Var KeyPoseModel::integral_maps(Tape& tape, const Var& f) const {
  // Two 3x3 convolutions of the same features with K outputs each, run as one with 2K: one pass
  // over the features instead of two in the forward and in both backward kernels, and a K-output
  // convolution leaves most of each invocation's output channels idle (bench model --profile: the
  // two heads took 17 % of the CPU recipe's step). The weights stay two parameters (checkpoints).
  const StreamScope scope(f->value.ctx().stream(), "head.maps");
  const ConvBn &prob = head_[0], &disp = head_[1];
  auto stack = [&](const Var& a, const Var& b) {  // along the first axis
    const std::int64_t rows = a->value.dim(0), rest = a->value.numel() / rows;
    std::vector<std::int64_t> both(a->value.shape().dims().begin(), a->value.shape().dims().end());
    both[0] = 2 * rows;
    return fn::reshape(
        tape,
        fn::concat_channels(tape, {fn::reshape(tape, a, {1, rows, rest, 1}), fn::reshape(tape, b, {1, rows, rest, 1})}),
        Shape(std::span<const std::int64_t>(both)));
  };
  return fn::conv2d(tape, f, stack(prob.conv.weight, disp.conv.weight), stack(prob.conv.bias, disp.conv.bias),
                    prob.conv.dilation);
}

KeyPoseModel::Output KeyPoseModel::forward(Tape& tape, const Var& images, bool training, bool layer_means) {
  const Tensor& im = images->value;
  KP_REQUIRE(
      im.shape().rank() == 4 && im.dim(1) == 6 && im.dim(2) == spec_.crop_height && im.dim(3) == spec_.crop_width,
      "model: input of shape ", im.shape().str(), "; this model takes [n, 6, ", spec_.crop_height, ", ",
      spec_.crop_width, "] (left and right crops)");
  const std::int64_t n = im.dim(0), k = spec_.num_kp;
  Output out;
  if (spec_.fusion == Fusion::late) {
    // One trunk and head, run on each image; disparity from the u difference:
    // d = u_left - u_right + offset (crop px), i.e. d_n = (uL_n - uR_n)/2 + offset/W.
    const Var left =
        trunk(tape, fn::slice_channels(tape, images, 0, 3), training, layer_means ? &out.layer_means : nullptr);
    HeadOut l = head(tape, left, training);
    if (!find_.empty() && training) out.find = find_map(tape, left, training);
    HeadOut r = head(tape, trunk(tape, fn::slice_channels(tape, images, 3, 3), training), training);
    Var du = fn::sub(tape, fn::slice_channels(tape, l.uv, 0, 1), fn::slice_channels(tape, r.uv, 0, 1));
    Var d = fn::channel_affine(tape, du, {0.5f}, {static_cast<float>(spec_.crop_offset) / spec_.crop_width});
    out.uvd = fn::reshape(tape, fn::concat_channels(tape, {l.uv, d}), {n, k, 3});
    out.prob = l.prob;
    return out;
  }
  Var x = spec_.fusion == Fusion::mono ? fn::slice_channels(tape, images, 0, 3) : images;
  const Var features = trunk(tape, x, training, layer_means ? &out.layer_means : nullptr);
  HeadOut h = head(tape, features, training);
  // The finder's map is trained with the crops; a crop's prediction has no use for it.
  if (!find_.empty() && training) out.find = find_map(tape, features, training);
  out.uvd = fn::reshape(tape, fn::concat_channels(tape, {h.uv, h.d}), {n, k, 3});
  out.prob = h.prob;
  return out;
}

std::vector<ops::Window> KeyPoseModel::search_windows(std::int64_t h, std::int64_t w, const ops::Window& where) const {
  KP_REQUIRE(where.top >= 0 && where.left >= 0 && where.h >= 1 && where.w >= 1 && where.top + where.h <= h &&
                 where.left + where.w <= w,
             "model: the search window ", where.h, "x", where.w, " at (", where.top, ", ", where.left,
             ") is not inside the ", h, "x", w, " image");
  // Backwards from the map: a 3x3 convolution of dilation d reads d pixels around each output
  // (clipped at the image, where the whole image's pass pads with zeros too).
  // Each window is then widened to a multiple of 8 columns and 4 rows where the image allows (the
  // convolutions' fast kernels read rows in pairs; odd widths cost more than the pixels saved).
  std::vector<ops::Window> windows{where};
  auto round_up = [](std::int64_t start, std::int64_t size, std::int64_t multiple, std::int64_t limit) {
    const std::int64_t rounded = std::min(limit, (size + multiple - 1) / multiple * multiple);
    return std::pair{std::min(start, limit - rounded), rounded};
  };
  auto grow = [&](const ops::Window& a, std::int64_t d) {
    const std::int64_t top = std::max<std::int64_t>(0, a.top - d), left = std::max<std::int64_t>(0, a.left - d);
    const auto [t, rows] = round_up(top, std::min(h, a.top + a.h + d) - top, 4, h);
    const auto [l, cols] = round_up(left, std::min(w, a.left + a.w + d) - left, 8, w);
    return ops::Window{t, l, rows, cols};
  };
  for (auto l = find_.rbegin(); l != find_.rend(); ++l)
    windows.insert(windows.begin(), grow(windows.front(), l->conv.dilation));
  for (auto l = trunk_.rbegin(); l != trunk_.rend(); ++l)
    windows.insert(windows.begin(), grow(windows.front(), l->conv.dilation));
  // A layer runs on more than it must read unless the window is well under what the layer before
  // gave: a cut copies the whole tensor, and a layer run on more is exact on its window still.
  constexpr double kWorthCutting = 0.8;
  ops::Window have{0, 0, h, w};
  for (std::size_t i = 0; i + 1 < windows.size(); ++i) {
    if (static_cast<double>(windows[i].h * windows[i].w) <= kWorthCutting * static_cast<double>(have.h * have.w))
      have = windows[i];
    windows[i] = have;
  }
  return windows;
}

Var KeyPoseModel::search_map(Tape& tape, const Var& images, const ops::Window& where) {
  const Tensor& im = images->value;
  KP_REQUIRE(!find_.empty(),
             "find: this model has no finder's head (it was trained without loss_find): give a box or a "
             "centre, or train a model with loss_find and negative_crops (README, 'Without a box')");
  KP_REQUIRE(
      im.shape().rank() == 4 && im.dim(1) == 6 && im.dim(2) >= spec_.crop_height && im.dim(3) >= spec_.crop_width,
      "model: search input of shape ", im.shape().str(), "; need [n, 6, H, W] at least as large as a crop (",
      spec_.crop_height, "x", spec_.crop_width, ")");
  const std::vector<ops::Window> windows = search_windows(im.dim(2), im.dim(3), where);
  // x holds the window `have` of the image, cut before a layer to the window it runs on.
  ops::Window have{0, 0, im.dim(2), im.dim(3)};
  auto cut = [&](const Var& v, const ops::Window& want) {
    if (want.top == have.top && want.left == have.left && want.h == have.h && want.w == have.w) return v;
    const Var c = fn::crop_spatial(tape, v, {want.top - have.top, want.left - have.left, want.h, want.w});
    have = want;
    return c;
  };
  Var x = spec_.fusion == Fusion::early ? images : fn::slice_channels(tape, images, 0, 3);
  for (std::size_t i = 0; i < trunk_.size() + find_.size(); ++i)
    x = block(tape, i < trunk_.size() ? trunk_[i] : find_[i - trunk_.size()], cut(x, windows[i]), false);
  return cut(x, windows.back());
}

void KeyPoseModel::init_output_bias(const std::vector<float>& mean) {
  const std::size_t k = static_cast<std::size_t>(spec_.num_kp);
  KP_REQUIRE(mean.size() == 3 * k, "init_output_bias: ", mean.size(), " values for ", k, " keypoints (need 3 each)");
  std::vector<float> b;
  if (spec_.regression) {
    for (std::size_t j = 0; j < k; ++j)
      for (std::size_t c = 0; c < (spec_.fusion == Fusion::late ? 2u : 3u); ++c) b.push_back(mean[j * 3 + c]);
    head_.back().conv.bias->value.upload(b);
  } else if (head_.size() > 1) {
    for (std::size_t j = 0; j < k; ++j) b.push_back(mean[j * 3 + 2]);
    head_[1].conv.bias->value.upload(b);
  }
}

void KeyPoseModel::sync_batch_norm(Collective* group) {
  for (auto* layers : {&trunk_, &head_, &find_})
    for (auto& l : *layers)
      if (l.bn) l.bn->state.sync = group;
}

std::vector<KeyPoseModel::LayerView> KeyPoseModel::views(const std::vector<ConvBn>& layers) {
  std::vector<LayerView> v;
  for (const auto& l : layers) {
    LayerView x{l.name, l.conv.dilation, &l.conv.weight->value, l.conv.bias ? &l.conv.bias->value : nullptr};
    if (l.bn) {
      x.gamma = l.bn->gamma ? &l.bn->gamma->value : nullptr;
      x.beta = &l.bn->beta->value;
      x.running_mean = &l.bn->state.running_mean;
      x.running_var = &l.bn->state.running_var;
    }
    v.push_back(x);
  }
  return v;
}

int KeyPoseModel::tune(Context& ctx, std::int64_t n, bool training,
                       const std::function<void(int done, int layers, int tuned)>& after_layer) const {
  const std::int64_t h = spec_.crop_height, w = spec_.crop_width;
  int tuned = 0, done = 0;
  const std::vector<const ConvBn*> all = layers();
  const int count = static_cast<int>(all.size());
  for (const ConvBn* layer : all) {
    const ConvBn& l = *layer;
    ++done;
    std::vector<std::int64_t> ws(l.conv.weight->value.shape().dims().begin(),
                                 l.conv.weight->value.shape().dims().end());
    if (!spec_.regression && head_.size() > 1 && (&l == &head_[0] || &l == &head_[1])) {
      if (&l != &head_[0]) {  // the two maps run as one (integral_maps)
        if (after_layer) after_layer(done, count, tuned);
        continue;
      }
      ws[0] *= 2;
    }
    tuned += static_cast<int>(ops::tune_conv2d(ctx, {n, ws[1], h, w}, Shape(std::span<const std::int64_t>(ws)),
                                               l.conv.dilation, l.bn.has_value(), training)
                                  .size());
    if (after_layer) after_layer(done, count, tuned);
  }
  return tuned;
}

int KeyPoseModel::tune_search(Context& ctx, std::int64_t n, std::int64_t h, std::int64_t w,
                              const ops::Window& where) const {
  KP_REQUIRE(!find_.empty(), "tune: this model has no finder's head to search with");
  const std::vector<ops::Window> windows = search_windows(h, w, where);
  int tuned = 0;
  for (std::size_t i = 0; i < trunk_.size() + find_.size(); ++i) {
    const ConvBn& l = i < trunk_.size() ? trunk_[i] : find_[i - trunk_.size()];
    tuned += static_cast<int>(ops::tune_conv2d(ctx, {n, l.conv.weight->value.dim(1), windows[i].h, windows[i].w},
                                               l.conv.weight->value.shape(), l.conv.dilation, l.bn.has_value(), false)
                                  .size());
  }
  return tuned;
}

std::vector<LayerInfo> KeyPoseModel::summary(std::int64_t n) const {
  const std::int64_t h = spec_.crop_height, w = spec_.crop_width, k = spec_.num_kp;
  std::vector<LayerInfo> rows;
  const std::string twice = spec_.fusion == Fusion::late ? " (x2, shared)" : "";
  rows.push_back({"input", Shape{n, 6, h, w}, 0, 0});
  auto add = [&](const ConvBn& l, const Shape& out, const std::string& note) {
    rows.push_back(layer_info(l, l.name + note, out));
  };
  for (const auto& l : trunk_) add(l, {n, spec_.channels, h, w}, twice);
  if (spec_.regression) {
    add(head_[0], {n, spec_.head_channels, h, w}, twice);
    add(head_[1], {n, spec_.head_channels, h, w}, twice);
    add(head_[2], {n, head_[2].conv.weight->value.dim(0), h, w}, twice);
    rows.push_back({"head.spatial_mean" + twice, Shape{n, head_[2].conv.weight->value.dim(0)}, 0, 0});
  } else {
    add(head_[0], {n, k, h, w}, twice);
    rows.push_back({"head.softmax + expected uv" + twice, Shape{n, k, 2}, 0, 0});
    if (head_.size() > 1) {
      add(head_[1], {n, k, h, w}, "");
      rows.push_back({"head.expected disparity", Shape{n, k}, 0, 0});
    }
    if (!find_.empty()) {
      add(find_[0], {n, spec_.channels, h, w}, "");
      add(find_[1], {n, 1, h, w}, "");
    }
  }
  rows.push_back({"output uvd", Shape{n, k, 3}, 0, 0});
  return rows;
}

}  // namespace kp
