// The RGB-D baseline (keypose/densefusion.h) on the sample's frames with a depth image drawn for
// them: untrained (zero offsets, equal confidences) each keypoint is the mean of its crop's points,
// expressed in KeyPose's normalised (u, v, d) as the crop's own geometry gives it; every
// parameter gets a gradient; and a few Adam steps on one batch fit it (the forward and backward
// are wired: each op's gradient is checked in the op table).
#include <gtest/gtest.h>

#include <filesystem>

#include "keypose/batch_tensors.h"
#include "keypose/data/depth_io.h"
#include "keypose/data/loader.h"
#include "keypose/densefusion.h"
#include "keypose/loss.h"

namespace kp {
namespace {

namespace fs = std::filesystem;
const fs::path kData = KEYPOSE_TEST_DATA;

Context& ctx() {
  static Context c(ContextOptions{.poison_new_tensors = true});
  return c;
}

// A small DenseFusion config: the CPU recipe's model camera and crop, a tiny colour trunk.
TrainConfig small_config(double head_init) {
  return parse_config(
             "model_camera: [378, 212, 200]\nmodel_params:\n  network: densefusion\n  num_points: 64\n"
             "  global_features: 64\n  num_filters: 4\n  dilations: [1, 2]\n  crop: [96, 80, 42]\n"
             "  batchnorm: [0.9, 1.0e-5, False]\n  head_init: " +
                 std::to_string(head_init) + "\n",
             "densefusion_test", ".")
      .config;
}

// The sample's three frames with a depth image: a plane tilted in depth, 0.6 to 0.8 m.
class DenseFusion : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("keypose_densefusion_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::copy(kData / "tod_sample", dir_, fs::copy_options::recursive);
    for (const char* id : {"000001", "000002", "000003"}) {
      cv::Mat z(720, 1280, CV_32F);
      for (int y = 0; y < 720; ++y)
        for (int x = 0; x < 1280; ++x) z.at<float>(y, x) = 0.6f + 0.2f * static_cast<float>(x + y) / 2000.0f;
      tod::write_depth(tod::depth_path(dir_ / "bottle_0/texture_5_pose_0", id, tod::DepthSource::sensor), z);
    }
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static tod::HostBatch batch(const TrainConfig& cfg, bool training) {
    const tod::Dataset d = tod::read_dataset({dir_});
    tod::LoaderOptions o;
    o.batch_size = 3;
    o.training = training;
    tod::Loader l(d, cfg, o);
    return *l.next();
  }
  static fs::path dir_;
};
fs::path DenseFusion::dir_;

TEST_F(DenseFusion, UntrainedEachKeypointIsTheMeanOfItsPoints) {
  const TrainConfig cfg = small_config(0);
  const tod::HostBatch b = batch(cfg, false);
  const ModelSpec spec = model_spec(cfg, b.num_kp);
  DenseFusionModel model(ctx(), spec, 1);
  Tape tape;
  const BatchTensors t = upload_batch(ctx(), b);
  const DenseFusionModel::Output out = model.forward(tape, make_var(t.images), upload_points(ctx(), b), true);
  ASSERT_EQ(out.uvd->value.shape(), (Shape{3, b.num_kp, 3}));
  const std::vector<float> xyz = out.xyz->value.download(), uvd = out.uvd->value.download();
  for (int s = 0; s < b.size; ++s) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int i = 0; i < b.num_points; ++i)
      for (int c = 0; c < 3; ++c) mean[c] += b.points[static_cast<std::size_t>((s * b.num_points + i) * 3 + c)];
    mean /= b.num_points;
    // The crop's geometry: Q takes crop (u, v, d) to the camera; its inverse takes the mean back.
    Eigen::Matrix4d q;
    for (int i = 0; i < 16; ++i) q(i / 4, i % 4) = b.crop_to_camera[static_cast<std::size_t>(s * 16 + i)];
    const Eigen::Vector4d h = q.inverse() * mean.homogeneous();
    const Eigen::Vector3d want = normalise_uvd(h.head<3>() / h[3], b.width, b.height);
    for (int k = 0; k < b.num_kp; ++k) {
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(xyz[static_cast<std::size_t>((s * b.num_kp + k) * 3 + c)], mean[c], 1e-5) << s << " " << k;
        EXPECT_NEAR(uvd[static_cast<std::size_t>((s * b.num_kp + k) * 3 + c)], want[c], 1e-4) << s << " " << k;
      }
    }
  }
}

TEST_F(DenseFusion, EveryParameterLearnsAndABatchIsFitted) {
  const TrainConfig cfg = small_config(0.01);
  const tod::HostBatch b = batch(cfg, true);
  const ModelSpec spec = model_spec(cfg, b.num_kp);
  DenseFusionModel model(ctx(), spec, 3);
  Adam adam(model.parameters(1e-5f), {0.9f, 0.999f, 1e-8f, 5.0f});
  const auto perms = tod::symmetric_permutations(b.num_kp, {0});
  const BatchTensors t = upload_batch(ctx(), b);
  const PointInputs points = upload_points(ctx(), b);
  const LossTargets targets = loss_targets(ctx(), b, model_spec(small_config(0.01), b.num_kp), perms, 8.0);
  float first = 0, last = 0;
  for (int step = 0; step < 80; ++step) {
    Tape tape;
    const DenseFusionModel::Output out = model.forward(tape, make_var(t.images), points, true);
    KeyPoseModel::Output as_keypose;
    as_keypose.uvd = out.uvd;
    const Loss loss = keypose_loss(tape, as_keypose, targets, {});
    tape.backward(loss.total);
    if (step == 0)
      for (const Parameter& p : model.parameters(0)) {
        ASSERT_TRUE(p.var->has_grad) << p.var->name;
        double norm = 0;
        for (float g : p.var->grad.download()) norm += std::abs(g);
        EXPECT_GT(norm, 0) << p.var->name << ": no gradient reaches it";
      }
    adam.step(0.003f);
    const float v = loss.total->value.download()[0];
    ASSERT_TRUE(std::isfinite(v)) << "step " << step;
    if (step == 0) first = v;
    last = v;
  }
  EXPECT_LT(last, 0.1f * first) << "from " << first << " to " << last;
}

}  // namespace
}  // namespace kp
