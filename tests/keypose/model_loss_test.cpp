// The KeyPose model's shapes and parameter counts (against a count written out here), forward
// passes of the full-size models on lavapipe, and the losses against a CPU reference and finite
// differences, including the minimum over symmetric permutations.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>

#include "core/error.h"
#include "keypose/data/targets.h"
#include "keypose/loss.h"
#include "tests/expect_error.h"

namespace kp {
namespace {

using test::expect_error;

Context& ctx() {
  // Every tensor starts as NaN, so an element no kernel writes fails the comparisons.
  static Context c(ContextOptions{.poison_new_tensors = true});
  return c;
}

std::int64_t trainable(const std::vector<LayerInfo>& rows) {
  std::int64_t t = 0;
  for (const auto& r : rows) t += r.trainable;
  return t;
}
std::int64_t non_trainable(const std::vector<LayerInfo>& rows) {
  std::int64_t t = 0;
  for (const auto& r : rows) t += r.non_trainable;
  return t;
}

struct FullModel {
  int channels;
  bool regression;
};

void PrintTo(const FullModel& m, std::ostream* os) {
  *os << m.channels << (m.regression ? " regression" : " integral");
}

class FullSize : public ::testing::TestWithParam<FullModel> {};

TEST_P(FullSize, BuildsRunsAndCountsParameters) {
  const auto [c, regression] = GetParam();
  TrainConfig cfg;
  cfg.model.num_filters = c;
  cfg.model.use_regress = regression;
  const ModelSpec spec = model_spec(cfg, 2);
  ASSERT_EQ(spec.dilations.size(), 14u);
  KeyPoseModel model(ctx(), spec, 1);
  // Independent count: 14 3x3 convs without bias (6 -> C, then C -> C), each with a batch norm
  // holding beta (trainable) and running mean and variance.
  std::int64_t expect = 6 * c * 9 + 13 * c * c * 9 + 14 * c;
  std::int64_t expect_nt = 14 * 2 * c;
  if (regression) {
    expect += c * 64 + 64 + 64 * 64 + 64 + 64 * 6 + 6;  // 1x1 C->64 + BN, 1x1 64->64 + BN, 1x1 64->3K + bias
    expect_nt += 2 * 64 * 2;
  } else {
    expect += 2 * (c * 2 * 9 + 2);  // 3x3 C->K (+bias) twice: probabilities and disparities
  }
  const auto rows = model.summary(1);
  EXPECT_EQ(trainable(rows), expect);
  EXPECT_EQ(non_trainable(rows), expect_nt);
  std::int64_t in_state = 0;
  for (const auto& [name, t] : model.state()) in_state += t.numel();
  EXPECT_EQ(in_state, expect + expect_nt);
  std::int64_t in_params = 0;
  for (const auto& p : model.parameters(1e-5f)) in_params += p.var->value.numel();
  EXPECT_EQ(in_params, expect);

  Tape tape;
  tape.set_enabled(false);
  std::vector<float> img(6 * 120 * 180);
  std::mt19937 rng(2);
  std::normal_distribution<float> d;
  for (auto& v : img) v = d(rng);
  const auto out = model.forward(tape, make_var(Tensor::from(ctx(), {1, 6, 120, 180}, img)), false);
  EXPECT_EQ(out.uvd->value.shape(), Shape({1, 2, 3}));
  for (float v : out.uvd->value.download()) EXPECT_TRUE(std::isfinite(v));
}

INSTANTIATE_TEST_SUITE_P(Models, FullSize,
                         ::testing::Values(FullModel{48, true}, FullModel{64, true}, FullModel{48, false}),
                         [](const auto& i) {
                           return std::to_string(i.param.channels) + (i.param.regression ? "_regression" : "_integral");
                         });

TEST(Model, LateFusionAndMonoVariantsRun) {
  for (const char* variant : {"late", "mono"}) {
    TrainConfig cfg;
    cfg.model.num_filters = 4;
    cfg.model.dilations = {1, 2};
    cfg.model.use_stereo = std::string(variant) != "mono";
    cfg.model.late_fusion = std::string(variant) == "late";
    for (bool regression : {true, false}) {
      cfg.model.use_regress = regression;
      KeyPoseModel m(ctx(), model_spec(cfg, 3), 1);
      Tape tape;
      Var x = make_var(Tensor::full(ctx(), {2, 6, 120, 180}, 0.1f));
      const auto out = m.forward(tape, x, true);
      EXPECT_EQ(out.uvd->value.shape(), Shape({2, 3, 3})) << variant;
      Var loss = fn::sum_squares(tape, out.uvd);
      tape.backward(loss);
      EXPECT_TRUE(std::isfinite(loss->value.download()[0]));
      EXPECT_EQ(m.summary(2).front().output, Shape({2, 6, 120, 180}));
    }
  }
}

TEST(Model, FusedInferenceMatchesTheLayerByLayerPath) {
  for (bool regression : {true, false}) {
    TrainConfig cfg;
    cfg.model.num_filters = 8;
    cfg.model.dilations = {1, 4, 2};
    cfg.model.use_regress = regression;
    cfg.model.bn_scale = true;
    KeyPoseModel m(ctx(), model_spec(cfg, 2), 3);
    std::mt19937 rng(9);
    std::normal_distribution<float> d;
    std::vector<float> img(static_cast<std::size_t>(2 * 6 * 120 * 180));
    for (auto& v : img) v = d(rng);
    Var x = make_var(Tensor::from(ctx(), {2, 6, 120, 180}, img));
    {  // a training step moves the running statistics away from 0 and 1
      Tape t;
      m.forward(t, x, true);
    }
    Tape layered;  // enabled: the layer-by-layer inference path
    const auto a = m.forward(layered, x, false).uvd->value.download();
    Tape fused;
    fused.set_enabled(false);
    const auto b = m.forward(fused, x, false).uvd->value.download();
    ASSERT_EQ(a.size(), b.size());
    double num = 0, den = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      num += (a[i] - b[i]) * (a[i] - b[i]);
      den += a[i] * a[i];
    }
    EXPECT_LT(std::sqrt(num / den), 1e-4) << (regression ? "regression" : "integral");
  }
}

// The integral head's two maps run as one convolution (KeyPoseModel::integral_maps). Checked from
// outside: a constant disparity map (zero weights, bias b) predicts exactly b and uniform logits
// the crop's mean grid point, each with the other map's weights random; and the gradients that reach each of the two
// parameters match finite differences of the loss.
TEST(Model, IntegralHeadMapsAreTheirOwnConvolutions) {
  TrainConfig cfg;
  cfg.model.num_filters = 4;
  cfg.model.dilations = {1, 2};
  cfg.model.use_regress = false;
  cfg.model.crop_width = 24;
  cfg.model.crop_height = 16;
  KeyPoseModel m(ctx(), model_spec(cfg, 2), 5);
  std::map<std::string, Var> params;
  for (const auto& p : m.parameters(0)) params[p.var->name] = p.var;
  ASSERT_TRUE(params.count("head.prob.conv.weight") && params.count("head.disp.conv.bias"));
  std::mt19937 rng(4);
  std::normal_distribution<float> nd;
  std::vector<float> img(2 * 6 * 16 * 24);
  for (auto& v : img) v = nd(rng);
  Var x = make_var(Tensor::from(ctx(), {2, 6, 16, 24}, img));
  auto set = [&](const std::string& name, std::vector<float> v) { params.at(name)->value.upload(v); };
  auto numel = [&](const std::string& name) { return static_cast<std::size_t>(params.at(name)->value.numel()); };

  const auto saved_pw = params.at("head.prob.conv.weight")->value.download();
  const auto saved_dw = params.at("head.disp.conv.weight")->value.download();
  // Each check zeroes one map's weights and leaves the other's random, so maps that were swapped
  // or mixed would show.
  auto check = [&](bool uniform_prob) {
    Tape tape;
    const auto uvd = m.forward(tape, x, true).uvd->value.download();  // [2, 2, 3]
    for (int s = 0; s < 2; ++s)
      for (int k = 0; k < 2; ++k) {
        const float* p = &uvd[static_cast<std::size_t>((s * 2 + k) * 3)];
        if (uniform_prob) {  // uniform probabilities: the mean pixel index (W-1)/2, normalised by 2/W - 1
          EXPECT_NEAR(p[0], (23.0f / 2) * 2 / 24 - 1, 1e-5);
          EXPECT_NEAR(p[1], (15.0f / 2) * 2 / 16 - 1, 1e-5);
        } else {  // a constant disparity map
          EXPECT_NEAR(p[2], k == 0 ? 0.25f : -0.5f, 1e-5);
        }
      }
  };
  set("head.prob.conv.weight", std::vector<float>(numel("head.prob.conv.weight"), 0.0f));
  set("head.prob.conv.bias", {0.0f, 0.0f});
  check(true);
  set("head.prob.conv.weight", saved_pw);
  set("head.prob.conv.bias", {0.1f, -0.2f});
  set("head.disp.conv.weight", std::vector<float>(numel("head.disp.conv.weight"), 0.0f));
  set("head.disp.conv.bias", {0.25f, -0.5f});
  check(false);
  set("head.disp.conv.weight", saved_dw);
  auto loss_of = [&] {
    Tape tape;
    return static_cast<double>(fn::sum_squares(tape, m.forward(tape, x, true).uvd)->value.download()[0]);
  };
  Tape tape;
  Var loss = fn::sum_squares(tape, m.forward(tape, x, true).uvd);
  tape.backward(loss);
  for (const char* name : {"head.prob.conv.weight", "head.disp.conv.weight", "head.disp.conv.bias"}) {
    const auto grad = params.at(name)->grad.download();
    auto w = params.at(name)->value.download();
    for (std::size_t i : {std::size_t{0}, numel(name) / 2, numel(name) - 1}) {
      const float eps = 1e-2f, w0 = w[i];
      w[i] = w0 + eps;
      set(name, w);
      const double up = loss_of();
      w[i] = w0 - eps;
      set(name, w);
      const double down = loss_of();
      w[i] = w0;
      set(name, w);
      const double fd = (up - down) / (2 * eps);
      EXPECT_NEAR(grad[i], fd, 2e-2 * std::abs(fd) + 1e-4) << name << "[" << i << "]";
    }
  }
}

TEST(Model, RejectsInputOfTheWrongSize) {
  TrainConfig cfg;
  cfg.model.num_filters = 4;
  cfg.model.dilations = {1};
  KeyPoseModel m(ctx(), model_spec(cfg, 2), 1);
  Tape tape;
  try {
    m.forward(tape, make_var(Tensor::zeros(ctx(), {1, 6, 64, 96})), false);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) { EXPECT_NE(std::string(e.what()).find("[1, 6, 64, 96]"), std::string::npos) << e.what(); }
}

// ---- Losses ----

// A random batch with K keypoints, n samples, some projection views padded.
tod::HostBatch random_batch(int n, int k, int w, int h, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  tod::HostBatch b;
  b.size = n;
  b.num_kp = k;
  b.width = w;
  b.height = h;
  tod::CameraModel cam{400, 400, 370, 210, 0.12, 756, 424};
  for (int s = 0; s < n; ++s) {
    tod::View left;
    left.camera = cam;
    left.world_to_camera.topRightCorner<3, 1>() = Eigen::Vector3d(0.1 * u(rng), -0.05, 0.02);
    tod::CropWindow crop = tod::crop_window(360 + 20 * u(rng), 200 + 20 * u(rng), {w, h, 30, 10});
    for (int j = 0; j < k; ++j)
      left.keypoints.push_back({crop.left_x + 0.2 * w + 0.6 * w * u(rng), crop.top + 0.2 * h + 0.6 * h * u(rng),
                                0.6 + 0.3 * u(rng), u(rng) > 0.15});
    std::vector<tod::View> proj;
    for (int v = 0; v < 3 + s % 3; ++v) {
      tod::View o = left;
      o.world_to_camera.topRightCorner<3, 1>() += Eigen::Vector3d(0.05 * (v + 1), 0.01 * v, -0.02 * v);
      for (int j = 0; j < k; ++j) {
        const Eigen::Vector3d c = tod::apply(o.world_to_camera, left.world_point(static_cast<std::size_t>(j)));
        const Eigen::Vector3d uvd = o.camera.xyz_to_uvd(c);
        o.keypoints[static_cast<std::size_t>(j)] = {uvd.x() + 3 * (u(rng) - 0.5), uvd.y(), c.z(), u(rng) > 0.1};
      }
      proj.push_back(o);
    }
    const tod::SampleTargets t = tod::make_targets(left, proj, crop);
    tod::Sample smp;
    smp.left = cv::Mat(h, w, CV_8UC3, cv::Scalar::all(100));
    smp.right = smp.left;
    smp.crop = crop;
    smp.targets = t;
    smp.source = "s" + std::to_string(s);
    auto one = tod::assemble_batch({smp});
    auto append = [](std::vector<float>& a, const std::vector<float>& x) { a.insert(a.end(), x.begin(), x.end()); };
    append(b.images, one.images);
    append(b.uvd, one.uvd);
    append(b.visible, one.visible);
    append(b.crop_to_camera, one.crop_to_camera);
    append(b.to_world, one.to_world);
    append(b.proj, one.proj);
    append(b.proj_valid, one.proj_valid);
    append(b.proj_uv, one.proj_uv);
    append(b.proj_visible, one.proj_visible);
    append(b.crop_origin, one.crop_origin);
    b.sources.push_back(smp.source);
  }
  return b;
}

// The loss of normalised predictions pred [n, K, 3] and maps prob [n, K, H, W], in double, from
// the batch's own matrices (not the device's folded ones).
double reference_loss(const tod::HostBatch& b, const std::vector<double>& pred, const std::vector<double>& prob,
                      const std::vector<std::vector<int>>& perms, const LossWeights& w, double dw = 1.0,
                      const std::vector<double>& find = {}, bool find_mask = false) {
  const int n = b.size, k = b.num_kp, W = b.width, H = b.height;
  auto mat = [](const std::vector<float>& v, std::size_t at) {
    Eigen::Matrix4d m;
    for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = v[at + static_cast<std::size_t>(i)];
    return m;
  };
  double total = 0;
  for (int s = 0; s < n; ++s) {
    const auto us = static_cast<std::size_t>(s);
    double best = INFINITY;
    for (const auto& perm : perms) {
      double kp_term = 0, proj_term = 0, loc = 0, level = 0;
      int valid = 0;
      for (int v = 0; v < 5; ++v) valid += b.proj_valid[us * 5 + static_cast<std::size_t>(v)] > 0;
      for (int j = 0; j < k; ++j) {
        const std::size_t pj = us * k + static_cast<std::size_t>(j), lj = us * k + static_cast<std::size_t>(perm[j]);
        const Eigen::Vector3d pn(pred[pj * 3], pred[pj * 3 + 1], pred[pj * 3 + 2]);
        const Eigen::Vector3d px = pixel_uvd(pn, W, H);
        const Eigen::Vector3d t(b.uvd[lj * 3], b.uvd[lj * 3 + 1], b.uvd[lj * 3 + 2]);
        const Eigen::Vector3d d = px - t;
        kp_term +=
            b.visible[lj] * (std::pow(d.x() * 2 / W, 2) + std::pow(d.y() * 2 / H, 2) + dw * std::pow(d.z() / W, 2));
        const Eigen::Vector4d cam = mat(b.crop_to_camera, us * 16) * px.homogeneous();
        const Eigen::Vector4d world = mat(b.to_world, us * 16) * (cam / cam.w());
        for (int v = 0; v < 5; ++v) {
          const std::size_t vi = us * 5 + static_cast<std::size_t>(v);
          if (b.proj_valid[vi] == 0) continue;
          const Eigen::Vector4d q = mat(b.proj, vi * 16) * world;
          const std::size_t lv = vi * k + static_cast<std::size_t>(perm[j]);
          const double du = (q.x() / q.w() - b.proj_uv[lv * 2]) * 2 / W,
                       dv = (q.y() / q.w() - b.proj_uv[lv * 2 + 1]) * 2 / H;
          proj_term += b.proj_visible[lv] * (du * du + dv * dv) / valid;
        }
        if (!prob.empty())
          for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
              const double r2 = std::pow(x - t.x(), 2) + std::pow(y - t.y(), 2);
              loc += prob[(pj * H + static_cast<std::size_t>(y)) * W + static_cast<std::size_t>(x)] * b.visible[lj] *
                     (1 - std::exp(-r2 / (2 * kLocalitySigma * kLocalitySigma)));
            }
      }
      if (!find.empty()) {  // the finder's: towards the mask or a unit peak (sigma 8 px) at the keypoints' centroid
        double cu = 0, cv = 0;
        for (int j = 0; j < k; ++j) {
          cu += b.uvd[(us * k + static_cast<std::size_t>(j)) * 3] / k;
          cv += b.uvd[(us * k + static_cast<std::size_t>(j)) * 3 + 1] / k;
        }
        const bool away = !b.negative.empty() && b.negative[us] > 0;
        for (int y = 0; y < H; ++y)
          for (int x = 0; x < W; ++x) {
            const std::size_t px = (us * H + static_cast<std::size_t>(y)) * W + static_cast<std::size_t>(x);
            const double target = find_mask ? b.mask[px]
                                  : away    ? 0.0
                                            : std::exp(-(std::pow(x - cu, 2) + std::pow(y - cv, 2)) / (2 * 8.0 * 8.0));
            level +=
                std::pow(find[(us * H + static_cast<std::size_t>(y)) * W + static_cast<std::size_t>(x)] - target, 2) /
                (2 * M_PI * 8.0 * 8.0);
          }
      }
      best = std::min(best, w.kp * kp_term + w.proj * proj_term + w.prob * loc + w.find * level);
    }
    total += best;
  }
  return total / n;
}

struct LossSetup {
  tod::HostBatch batch;
  ModelSpec spec;
  std::vector<std::vector<int>> perms;
  std::vector<double> pred, prob, find;
};

LossSetup loss_setup(bool with_prob, const std::vector<int>& sym) {
  std::mt19937 rng(17);
  LossSetup s;
  s.spec.num_kp = 3;
  s.spec.crop_width = 24;
  s.spec.crop_height = 16;
  s.spec.regression = !with_prob;
  s.batch = random_batch(4, 3, 24, 16, rng);
  s.perms = tod::symmetric_permutations(3, sym);
  std::normal_distribution<double> d(0, 0.3);
  for (int i = 0; i < 4 * 3 * 3; ++i) s.pred.push_back(d(rng) + (i % 3 == 2 ? 0.4 : 0.0));
  if (with_prob) {
    for (int m = 0; m < 12; ++m) {
      std::vector<double> logits(24 * 16);
      double z = 0;
      for (auto& l : logits) z += std::exp(l = d(rng) * 3);
      for (auto l : logits) s.prob.push_back(std::exp(l) / z);
    }
  }
  return s;
}

// The network's outputs of a loss case: the predictions `pred` and the setup's maps.
KeyPoseModel::Output loss_outputs(const LossSetup& s, const std::vector<double>& pred) {
  const std::vector<float> pf(pred.begin(), pred.end());
  KeyPoseModel::Output out;
  out.uvd = make_var(Tensor::from(ctx(), {4, 3, 3}, pf), true);
  if (!s.prob.empty())
    out.prob = make_var(Tensor::from(ctx(), {4, 3, 16, 24}, std::vector<float>(s.prob.begin(), s.prob.end())));
  if (!s.find.empty())
    out.find = make_var(Tensor::from(ctx(), {4, 1, 16, 24}, std::vector<float>(s.find.begin(), s.find.end())), true);
  return out;
}

double device_loss(const LossSetup& s, const std::vector<double>& pred, const LossWeights& w, std::vector<float>* grad,
                   double dw = 1.0) {
  Tape tape;
  const KeyPoseModel::Output out = loss_outputs(s, pred);
  const LossTargets t = loss_targets(ctx(), s.batch, s.spec, s.perms, dw);
  const Loss l = keypose_loss(tape, out, t, w);
  if (grad) {
    tape.backward(l.total);
    *grad = out.uvd->grad.download();
  }
  return l.total->value.download()[0];
}

TEST(Loss, MatchesTheReferenceForEveryTerm) {
  for (bool with_prob : {false, true}) {
    const LossSetup s = loss_setup(with_prob, {0});
    for (const LossWeights w :
         {LossWeights{1, 0, 0}, LossWeights{0, 1, 0}, LossWeights{0, 0, 1}, LossWeights{1, 2.5f, 0.001f}}) {
      if (!with_prob && w.prob > 0 && w.kp == 0) continue;
      const double ref = reference_loss(s.batch, s.pred, s.prob, s.perms, w);
      const double gpu = device_loss(s, s.pred, w, nullptr);
      EXPECT_NEAR(gpu, ref, 1e-4 * std::max(1.0, std::abs(ref)))
          << "weights " << w.kp << " " << w.proj << " " << w.prob;
    }
  }
}

TEST(Loss, DisparityWeightScalesOnlyTheDisparityTerm) {
  for (bool with_prob : {false, true}) {
    const LossSetup s = loss_setup(with_prob, {0, 2});
    const LossWeights w{1, 2.5f, 0.001f};
    for (double dw : {0.25, 4.0, 16.0}) {
      const double ref = reference_loss(s.batch, s.pred, s.prob, s.perms, w, dw);
      EXPECT_NEAR(device_loss(s, s.pred, w, nullptr, dw), ref, 1e-4 * std::max(1.0, std::abs(ref))) << "weight " << dw;
      // The weight must matter: the reference at weight 1 is another number.
      EXPECT_GT(std::abs(ref - reference_loss(s.batch, s.pred, s.prob, s.perms, w)), 1e-3 * std::abs(ref))
          << "weight " << dw;
    }
    std::vector<float> grad;
    device_loss(s, s.pred, w, &grad, 4.0);
    for (std::size_t i = 0; i < s.pred.size(); ++i) {
      auto p = s.pred, m = s.pred;
      p[i] += 1e-6;
      m[i] -= 1e-6;
      const double numeric =
          (reference_loss(s.batch, p, s.prob, s.perms, w, 4.0) - reference_loss(s.batch, m, s.prob, s.perms, w, 4.0)) /
          2e-6;
      EXPECT_NEAR(grad[i], numeric, 2e-3 * std::max(1.0, std::abs(numeric))) << "element " << i;
    }
  }
  const LossSetup s = loss_setup(false, {0});
  EXPECT_THROW(loss_targets(ctx(), s.batch, s.spec, s.perms, 0.0), Error);
}

TEST(Loss, GradientsMatchFiniteDifferencesOfTheReference) {
  for (bool with_prob : {false, true}) {
    const LossSetup s = loss_setup(with_prob, {0, 2});
    const LossWeights w{1, 2.5f, 0.01f};
    std::vector<float> grad;
    device_loss(s, s.pred, w, &grad);
    for (std::size_t i = 0; i < s.pred.size(); ++i) {
      auto p = s.pred, m = s.pred;
      p[i] += 1e-6;
      m[i] -= 1e-6;
      const double numeric =
          (reference_loss(s.batch, p, s.prob, s.perms, w) - reference_loss(s.batch, m, s.prob, s.perms, w)) / 2e-6;
      EXPECT_NEAR(grad[i], numeric, 2e-3 * std::max(1.0, std::abs(numeric))) << "element " << i;
    }
  }
}

// The finder's term (loss_find): against the reference alone and with the others, on a batch
// with a crop away from the object (every keypoint invisible: its target is zero everywhere), at
// a symmetric permutation (the term is the same for each); its gradient in the map against finite
// differences of the reference.
TEST(Loss, TheFindersTermMatchesTheReferenceAndItsGradient) {
  LossSetup s = loss_setup(true, {0, 2});
  s.spec.find_head = true;
  for (int j = 0; j < 3; ++j) s.batch.visible[static_cast<std::size_t>(3 + j)] = 0;  // sample 1: a negative crop
  s.batch.negative = {0, 1, 0, 0};
  std::mt19937 rng(8);
  std::normal_distribution<double> d(0.2, 0.4);
  for (int i = 0; i < 4 * 16 * 24; ++i) s.find.push_back(d(rng));
  for (const LossWeights w : {LossWeights{0, 0, 0, 1}, LossWeights{1, 2.5f, 0.01f, 20}}) {
    const double ref = reference_loss(s.batch, s.pred, s.prob, s.perms, w, 1.0, s.find);
    EXPECT_NEAR(device_loss(s, s.pred, w, nullptr), ref, 1e-4 * std::max(1.0, std::abs(ref))) << "find " << w.find;
    EXPECT_GT(std::abs(ref - reference_loss(s.batch, s.pred, s.prob, s.perms, {w.kp, w.proj, w.prob, 0})),
              1e-3 * std::abs(ref))
        << "the term must count";
  }
  const LossWeights w{0, 0, 0, 1};
  Tape tape;
  const KeyPoseModel::Output out = loss_outputs(s, s.pred);
  ASSERT_TRUE(out.find);
  const Loss l = keypose_loss(tape, out, loss_targets(ctx(), s.batch, s.spec, s.perms), w);
  ASSERT_TRUE(l.find);
  tape.backward(l.total);
  const std::vector<float> grad = out.find->grad.download();
  std::mt19937 pick(5);
  for (int n = 0; n < 24; ++n) {
    const std::size_t i = std::uniform_int_distribution<std::size_t>(0, s.find.size() - 1)(pick);
    auto p = s.find, m = s.find;
    p[i] += 1e-4;
    m[i] -= 1e-4;
    const double numeric = (reference_loss(s.batch, s.pred, s.prob, s.perms, w, 1.0, p) -
                            reference_loss(s.batch, s.pred, s.prob, s.perms, w, 1.0, m)) /
                           2e-4;
    EXPECT_NEAR(grad[i], numeric, 2e-3 * std::max(1e-2, std::abs(numeric))) << "map pixel " << i;
  }
  // A map without targets for it (a spec without the finder's head) is refused.
  s.spec.find_head = false;
  expect_error([&] { keypose_loss(tape, out, loss_targets(ctx(), s.batch, s.spec, s.perms), w); },
               {"finder's map", "find_head"});
  // The mean targets skip the crop away from the object.
  std::vector<double> sum;
  std::size_t count = 0;
  accumulate_targets(s.batch, 24, 16, sum, count);
  EXPECT_EQ(count, 3u);
}

// The finder's mask target (find_target: mask): the batch's masks, soft and of any shape (a twin's
// crop all zero), against the reference, not the centroid's peak; a batch without masks refused.
TEST(Loss, TheFindersMaskTargetIsTheBatchsMasks) {
  LossSetup s = loss_setup(true, {0});
  s.spec.find_head = s.spec.find_mask = true;
  s.batch.negative = {0, 1, 0, 0};
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 4 * 16 * 24; ++i) {
    s.find.push_back(u(rng));
    s.batch.mask.push_back(i / (16 * 24) == 1 ? 0.0f : static_cast<float>(u(rng) < 0.3 ? u(rng) : 0.0));
  }
  const LossWeights w{0, 0, 0, 1};
  const double ref = reference_loss(s.batch, s.pred, s.prob, s.perms, w, 1.0, s.find, true);
  EXPECT_NEAR(device_loss(s, s.pred, w, nullptr), ref, 1e-4 * std::max(1.0, std::abs(ref)));
  EXPECT_GT(std::abs(ref - reference_loss(s.batch, s.pred, s.prob, s.perms, w, 1.0, s.find)), 1e-2 * ref)
      << "the mask, not the peak";
  s.batch.mask.clear();
  expect_error([&] { device_loss(s, s.pred, w, nullptr); }, {"mask target", "find_target: mask"});
}

TEST(Loss, PermutationPicksTheRightOrderOnASymmetricCase) {
  LossSetup s = loss_setup(false, {0, 1});
  // Predict every sample's labels with keypoints 0 and 1 swapped: a symmetric object.
  const int w = 24, h = 16;
  for (int smp = 0; smp < 4; ++smp)
    for (int j = 0; j < 3; ++j) {
      const int src = j == 2 ? 2 : 1 - j;
      const std::size_t lj = static_cast<std::size_t>(smp * 3 + src);
      const Eigen::Vector3d nu =
          normalise_uvd({s.batch.uvd[lj * 3], s.batch.uvd[lj * 3 + 1], s.batch.uvd[lj * 3 + 2]}, w, h);
      for (int c = 0; c < 3; ++c) s.pred[static_cast<std::size_t>((smp * 3 + j) * 3 + c)] = nu[c];
      s.batch.visible[static_cast<std::size_t>(smp * 3 + j)] = 1;
    }
  const LossWeights kp_only{1, 0, 0};
  EXPECT_NEAR(device_loss(s, s.pred, kp_only, nullptr), 0.0, 1e-9);
  s.perms = tod::symmetric_permutations(3, {0});
  EXPECT_GT(device_loss(s, s.pred, kp_only, nullptr), 0.01);
}

// The reported terms are those of each sample's best order: weighted, they add up to the total the
// loss trains (a mean over every order would add the orders it does not take).
TEST(Loss, ReportedTermsAreThoseOfEachSamplesBestOrder) {
  LossSetup s = loss_setup(true, {0, 1});
  Tape tape;
  const LossWeights w{1, 0.5f, 0.1f};
  const LossTargets t = loss_targets(ctx(), s.batch, s.spec, s.perms);
  ASSERT_EQ(t.perms, 2);
  const Loss l = keypose_loss(tape, loss_outputs(s, s.pred), t, w);
  const std::vector<Tensor> terms{l.total->value, l.per_sample->value, l.kp->value, l.proj->value, l.prob->value};
  const auto got = Tensor::download_all(terms);
  const LossTerms at = terms_at_best_order(t.perms, got[1], got[2], got[3], got[4], {});
  EXPECT_NEAR(w.kp * at.kp + w.proj * at.proj + w.prob * at.prob, got[0][0], 1e-5 * (1 + got[0][0]));
  double all_orders = 0;
  for (std::size_t i = 0; i < got[1].size(); ++i) all_orders += got[1][i] / static_cast<double>(got[1].size());
  EXPECT_GT(all_orders, got[0][0] + 1e-4);  // the case tells the two apart

  // By hand: sample 0 takes its second order, sample 1 its first.
  const LossTerms h = terms_at_best_order(2, {3, 1, 2, 5}, {10, 20, 30, 40}, {1, 2, 3, 4}, {}, {7, 8, 9, 6});
  EXPECT_DOUBLE_EQ(h.kp, 25);
  EXPECT_DOUBLE_EQ(h.proj, 2.5);
  EXPECT_DOUBLE_EQ(h.prob, 0);
  EXPECT_DOUBLE_EQ(h.find, 8.5);
  expect_error(
      [] {
        terms_at_best_order(2, {3, 1, 2}, {1, 2, 3}, {1, 2, 3}, {}, {});
      },
      {"3 per-sample values", "2 orders"});
}

TEST(Loss, WeightsRampAsConfigured) {
  ModelConfig m;
  EXPECT_FLOAT_EQ(loss_weights(m, 0).kp, 0.0f);
  EXPECT_FLOAT_EQ(loss_weights(m, 100).kp, 0.5f);
  EXPECT_FLOAT_EQ(loss_weights(m, 5000).proj, 0.0f);
  EXPECT_FLOAT_EQ(loss_weights(m, 7500).proj, 1.25f);
  EXPECT_FLOAT_EQ(loss_weights(m, 20000).proj, 2.5f);
  EXPECT_FLOAT_EQ(loss_weights(m, 3).prob, 0.001f);
}

}  // namespace
}  // namespace kp
