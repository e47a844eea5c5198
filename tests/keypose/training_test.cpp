// Learning, measured: the small CPU config (configs/small_cpu.yaml) trained on lavapipe on the
// real sample with augmentation (mirroring aside) fits jittered crops of its own training frames far better than
// the predict-the-mean baseline (both printed; accuracy on data the model never saw is the demo
// test's job, demo.beats_the_baseline); the saved checkpoint then evaluates and predicts to the same numbers;
// resuming is exact; and bad checkpoints, crops and cameras give clear errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <thread>

#include "core/error.h"
#include "keypose/checkpoint.h"
#include "keypose/data/model_camera.h"
#include "keypose/data/sample.h"
#include "keypose/predict.h"
#include "keypose/predictor.h"
#include "keypose/step_memory.h"
#include "keypose/trainer.h"
#include "tests/expect_error.h"

namespace kp {
namespace {

namespace fs = std::filesystem;
const fs::path kData = fs::path(KEYPOSE_TEST_DATA) / "tod_sample";
const fs::path kConfig = fs::path(KEYPOSE_SOURCE_DIR) / "configs/small_cpu.yaml";
const EvalCrops kValCrops{true, 48, 4242};

Context& ctx() {
  static Context c(ContextOptions{.poison_new_tensors = true});  // an element no op writes reads NaN
  return c;
}

using test::expect_error;

class Learning : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    out_ = fs::temp_directory_path() / "keypose_learning_model";
    fs::remove_all(out_);
    TrainOptions o;
    o.data = {kData};
    o.val = {kData};
    o.out = out_;
    o.val_crops = kValCrops;
    o.val_every = 200;
    o.steps = 400;  // the recipe's schedule, cut at 400 steps: the suite's time stays fixed
    config_ = new TrainConfig(load_config(kConfig).config);
    // Without the recipe's mirroring: this measures fitting the three frames themselves in 400
    // steps, and a mirrored pair (half the samples) is a view their validation crops never show
    // (with it: 19.4 mm against the baseline's 29.2 mm, not yet under 0.6x).
    config_->augment.mirror = false;
    result_ = new TrainResult(train(ctx(), *config_, o));
  }
  static void TearDownTestSuite() {
    delete result_;
    delete config_;
    fs::remove_all(out_);
  }
  static fs::path out_;
  static TrainConfig* config_;
  static TrainResult* result_;
};
fs::path Learning::out_;
TrainConfig* Learning::config_ = nullptr;
TrainResult* Learning::result_ = nullptr;

TEST_F(Learning, FitsJitteredCropsOfItsTrainingFramesFarBetterThanTheMean) {
  ASSERT_TRUE(result_->validation);
  const tod::Dataset d = tod::read_dataset({kData});
  const EvalReport base = evaluate_mean_baseline(d, d, *config_, 2, kValCrops);
  const auto& m = result_->validation->overall;
  std::printf(
      "validation on %d jittered crops after %lld steps: model 3D MAE %.1f mm (UV %.2f px, disparity %.2f px), "
      "predict-the-mean baseline %.1f mm (UV %.2f px, disparity %.2f px)\n",
      m.samples, static_cast<long long>(result_->steps), m.mae_mm, m.uv_px, m.disparity_px, base.overall.mae_mm,
      base.overall.uv_px, base.overall.disparity_px);
  EXPECT_EQ(m.samples, 48);
  EXPECT_LT(m.mae_mm, 0.6 * base.overall.mae_mm) << "well under the baseline";
  EXPECT_LT(m.uv_px, 0.5 * base.overall.uv_px);
}

TEST_F(Learning, CheckpointEvaluatesAndPredictsToTheSameNumbers) {
  LoadedModel m = load_model(ctx(), out_);
  EXPECT_EQ(m.info.step, result_->steps);
  EXPECT_EQ(to_yaml(m.info.config), to_yaml(*config_));
  const tod::Dataset d = tod::read_dataset({kData});
  const EvalReport again = evaluate(ctx(), *m.model, d, m.info.config, m.info.config.batch_size, {}, kValCrops);
  EXPECT_NEAR(again.overall.mae_mm, result_->validation->overall.mae_mm, 1e-6 * result_->validation->overall.mae_mm);
  EXPECT_NEAR(again.overall.disparity_px, result_->validation->overall.disparity_px, 1e-5);

  // predict on frame 000001 from its original images = evaluate's centroid crop of that frame.
  const EvalReport centroid = evaluate(ctx(), *m.model, d, m.info.config, 4);
  const tod::Sequence& s = d.sequences[0];
  const tod::StereoImages im = tod::load_images(s, s.frames[0]);
  PredictRequest req{im.left, im.right, s.params.camera, Eigen::Vector2d::Zero()};
  for (const auto& k : s.frames[0].left.kp_target.keypoints) req.center += Eigen::Vector2d(k.u, k.v) / 2;
  const CadModel cad = read_cad(fs::path(KEYPOSE_TEST_DATA) / "tod_objects/bottle_0.obj");
  const Prediction p = predict(ctx(), *m.model, m.info.config.model_camera, req, &cad);
  ASSERT_EQ(p.keypoints.size(), 2u);
  for (int k = 0; k < 2; ++k) {
    const KeypointResult& e = centroid.keypoints[static_cast<std::size_t>(k)];
    ASSERT_EQ(e.source, "bottle_0/texture_5_pose_0/000001");
    EXPECT_LT((p.keypoints[static_cast<std::size_t>(k)].uvd_model - e.predicted_uvd).norm(), 1e-3);
    EXPECT_LT((p.keypoints[static_cast<std::size_t>(k)].xyz - e.predicted_xyz).norm(), 1e-6);
  }
  ASSERT_TRUE(p.pose);
  EXPECT_FALSE(p.pose->determined);  // a bottle's two keypoints leave its spin open
  EXPECT_GT(p.device_ms, 0.0);
  // The pose maps the CAD keypoints close to the predicted ones (two points fit exactly up to
  // their distance mismatch).
  EXPECT_LT(p.pose->rms_m, 0.03);
}

// Test-time mirroring scores the mean of predict() on a frame and on its mirror image (flipped
// and swapped by hand, the camera's cx mirrored), taken back with mirror_uvd.
TEST_F(Learning, TestTimeMirroringAveragesTheFramesAndItsMirrorImagesPredictions) {
  LoadedModel m = load_model(ctx(), out_);
  const tod::Dataset d = tod::read_dataset({kData});
  EvalCrops mirrored;
  mirrored.mirror_average = true;
  const EvalReport r = evaluate(ctx(), *m.model, d, m.info.config, 4, {}, mirrored);
  EXPECT_EQ(r.keypoints.size(), evaluate(ctx(), *m.model, d, m.info.config, 4).keypoints.size());
  EXPECT_TRUE(r.unmirrored.empty());
  expect_error(
      [&] {
        evaluate(ctx(), *m.model, d, m.info.config, 4, {}, {true, 8, 1, true});
      },
      {"centroid crops only"});

  // The model-camera images with a camera of their own: predict() neither resizes nor shifts them.
  const tod::Sequence& s = d.sequences[0];
  const tod::ModelFrame f = tod::load_model_frame(s, s.frames[0], m.info.config.model_camera);
  const tod::CameraModel cam = f.left_view.camera;
  ASSERT_EQ(cam.resx, f.left.cols);
  auto centre = [](const tod::View& v) -> Eigen::Vector2d {
    return 0.5 * Eigen::Vector2d(v.keypoints[0].u + v.keypoints[1].u, v.keypoints[0].v + v.keypoints[1].v);
  };
  cv::Mat left, right;
  cv::flip(f.right, left, 1);
  cv::flip(f.left, right, 1);
  tod::CameraModel flipped = cam;
  flipped.cx = cam.resx - 1 - cam.cx;
  const auto& mc = m.info.config.model_camera;
  const Prediction a = predict(ctx(), *m.model, mc, {f.left, f.right, cam, centre(f.left_view)});
  const Prediction b =
      predict(ctx(), *m.model, mc, {left, right, flipped, centre(tod::mirror_view(f.left_view, cam.resx))});
  for (std::size_t k = 0; k < 2; ++k) {
    const Eigen::Vector3d pa = a.keypoints[k].uvd_model, pb = tod::mirror_uvd(b.keypoints[k].uvd_model, cam.resx);
    ASSERT_EQ(r.keypoints[k].source, "bottle_0/texture_5_pose_0/000001");
    EXPECT_LT((r.keypoints[k].predicted_uvd - 0.5 * (pa + pb)).norm(), 1e-3) << "kp " << k;
    EXPECT_GT((pa - pb).norm(), 0.01) << "the mirrored pass predicts on its own";
  }
}

// predict's test-time mirroring: the mean of predict() on the pair and, taken back with
// mirror_uvd, on its mirror image (flipped and swapped by hand, the camera's cx and the centre
// mirrored at the predicted disparity); the camera point and the pose follow the mean.
TEST_F(Learning, PredictorWithTestTimeMirroringAveragesThePairAndItsMirrorImage) {
  const fs::path cad_file = fs::path(KEYPOSE_TEST_DATA) / "tod_objects/bottle_0.obj";
  Predictor mirrored(out_, {.cad = cad_file, .mirror_average = true});
  LoadedModel m = load_model(ctx(), out_);
  const tod::Dataset d = tod::read_dataset({kData});
  const tod::Sequence& s = d.sequences[0];
  const tod::StereoImages im = tod::load_images(s, s.frames[1]);
  const tod::CameraModel cam = s.params.camera;
  PredictRequest req{im.left, im.right, cam, Eigen::Vector2d::Zero()};
  for (const auto& k : s.frames[1].left.kp_target.keypoints) req.center += Eigen::Vector2d(k.u, k.v) / 2;
  const Prediction p = mirrored.predict(req);

  const auto& mc = m.info.config.model_camera;
  const Prediction a = predict(ctx(), *m.model, mc, req);
  PredictRequest flipped{{}, {}, cam, {}};
  cv::flip(im.right, flipped.left, 1);
  cv::flip(im.left, flipped.right, 1);
  flipped.camera.cx = cam.resx - 1 - cam.cx;
  const double disparity = 0.5 * (a.keypoints[0].uvd_image.z() + a.keypoints[1].uvd_image.z());
  flipped.center = {cam.resx - 1 - (req.center.x() - disparity), req.center.y()};
  const Prediction b = predict(ctx(), *m.model, mc, flipped);
  const tod::ResizePlan plan = tod::plan_resize(cam, mc);
  const tod::CameraModel model_cam = tod::resize_camera(cam, plan);
  ASSERT_EQ(p.keypoints.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    const Eigen::Vector3d pa = a.keypoints[k].uvd_image, pb = tod::mirror_uvd(b.keypoints[k].uvd_image, cam.resx);
    const Eigen::Vector3d mean = 0.5 * (pa + pb);
    EXPECT_LT((p.keypoints[k].uvd_image - mean).norm(), 1e-3) << "kp " << k;
    EXPECT_GT((pa - pb).norm(), 0.01) << "the mirror image gives its own prediction";
    const Eigen::Vector3d model_uvd(plan.u(mean.x()), plan.v(mean.y()), mean.z() * plan.scale);
    EXPECT_LT((p.keypoints[k].xyz - model_cam.uvd_to_xyz(model_uvd)).norm(), 1e-6);
  }
  ASSERT_TRUE(p.pose);
  EXPECT_LT(p.pose->rms_m, 0.03);
  NetworkTensors t;
  expect_error([&] { mirrored.predict(std::span<const PredictRequest>(&req, 1), &t); }, {"one pass"});
}

// The library's Predictor (its own device context) gives predict()'s keypoints, spreads and
// poses for several crops in one pass and for calls from two threads at once.
TEST_F(Learning, PredictorGivesTheSameKeypointsInABatchAndFromTwoThreads) {
  const fs::path cad_file = fs::path(KEYPOSE_TEST_DATA) / "tod_objects/bottle_0.obj";
  const CadModel cad = read_cad(cad_file);
  const tod::Sequence s = tod::read_sequence(kData / "bottle_0/texture_5_pose_0");
  std::vector<PredictRequest> reqs;
  for (const auto& f : s.frames)
    for (const Eigen::Vector2d& shift : {Eigen::Vector2d(0, 0), Eigen::Vector2d(17, -9)}) {
      const tod::StereoImages im = tod::load_images(s, f);
      PredictRequest req{im.left, im.right, s.params.camera, shift};
      for (const auto& k : f.left.kp_target.keypoints) req.center += Eigen::Vector2d(k.u, k.v) / 2;
      reqs.push_back(req);
    }
  LoadedModel m = load_model(ctx(), out_);
  std::vector<Prediction> one_by_one;
  for (const auto& r : reqs) one_by_one.push_back(predict(ctx(), *m.model, m.info.config.model_camera, r, &cad));

  Predictor predictor(out_, {.cad = cad_file});
  EXPECT_EQ(predictor.num_keypoints(), 2);
  auto expect_same = [&](const Prediction& got, const Prediction& want) {
    ASSERT_EQ(got.keypoints.size(), 2u);
    for (std::size_t k = 0; k < 2; ++k) {
      const auto &g = got.keypoints[k], &w = want.keypoints[k];
      EXPECT_LT((g.uvd_image - w.uvd_image).norm(), 1e-3);
      EXPECT_LT((g.xyz - w.xyz).norm(), 1e-6);
      ASSERT_TRUE(g.spread_px && w.spread_px);  // the recipe's integral head gives one
      EXPECT_NEAR(*g.spread_px, *w.spread_px, 1e-3);
    }
    ASSERT_TRUE(got.pose);
    EXPECT_LT((got.pose->object_to_camera - want.pose->object_to_camera).norm(), 1e-5);
  };
  const std::vector<Prediction> batch = predictor.predict(reqs);
  ASSERT_EQ(batch.size(), reqs.size());
  for (std::size_t i = 0; i < reqs.size(); ++i) expect_same(batch[i], one_by_one[i]);
  EXPECT_GT((batch[0].keypoints[0].uvd_image - batch[2].keypoints[0].uvd_image).norm(), 1e-3)
      << "different frames give different keypoints";

  std::vector<Prediction> from_thread[2];
  std::vector<std::thread> threads;
  for (int t = 0; t < 2; ++t)
    threads.emplace_back([&, t] {
      for (int rep = 0; rep < 2; ++rep)
        for (std::size_t i = static_cast<std::size_t>(t); i < reqs.size(); i += 2)
          from_thread[t].push_back(predictor.predict(reqs[i]));
    });
  for (auto& th : threads) th.join();
  for (int t = 0; t < 2; ++t)
    for (std::size_t j = 0; j < from_thread[t].size(); ++j)
      expect_same(from_thread[t][j], one_by_one[static_cast<std::size_t>(t) + 2 * (j % (reqs.size() / 2))]);

  expect_error([&] { Predictor(out_, {.cad = fs::path(KEYPOSE_TEST_DATA) / "no_such.obj"}); }, {"no_such.obj"});
  expect_error([&] { Predictor(fs::temp_directory_path() / "keypose_no_model_here"); }, {"keypose_no_model_here"});
}

// With the probability head's weights and bias zeroed every keypoint's map is uniform: it sits
// at the crop's centre and its spread is the closed form sqrt((W^2 - 1 + H^2 - 1) / 12).
TEST_F(Learning, TheSpreadOfAUniformProbabilityMapIsItsClosedForm) {
  LoadedModel m = load_model(ctx(), out_);
  int zeroed = 0;
  for (auto& [name, t] : m.model->state())
    if (name.rfind("head.prob.", 0) == 0) {
      t.upload(std::vector<float>(static_cast<std::size_t>(t.numel()), 0.0f));
      ++zeroed;
    }
  ASSERT_EQ(zeroed, 2) << "weight and bias";
  const tod::Sequence s = tod::read_sequence(kData / "bottle_0/texture_5_pose_0");
  const tod::StereoImages im = tod::load_images(s, s.frames[0]);
  const PredictRequest req{im.left, im.right, s.params.camera, {640, 400}};
  const Prediction p = predict(ctx(), *m.model, m.info.config.model_camera, req);
  const double w = m.info.spec.crop_width, h = m.info.spec.crop_height;
  const double scale = tod::plan_resize(s.params.camera, m.info.config.model_camera).scale;
  for (const auto& k : p.keypoints) {
    EXPECT_NEAR(k.uvd_model.x(), p.crop.left_x + (w - 1) / 2, 1e-3);
    EXPECT_NEAR(k.uvd_model.y(), p.crop.top + (h - 1) / 2, 1e-3);
    ASSERT_TRUE(k.spread_px);
    EXPECT_NEAR(*k.spread_px, std::sqrt((w * w - 1 + h * h - 1) / 12) / scale, 1e-3);
  }
}

TEST_F(Learning, CheckpointOfAnotherConfigIsRefused) {
  TrainConfig other = *config_;
  other.model.num_filters = 8;
  KeyPoseModel m(ctx(), model_spec(other, 2), 1);
  expect_error([&] { load_weights(out_, m); },
               {"model.safetensors", "trunk.0.conv.weight", "another model configuration"});
}

// Weights holding a NaN are not written over a checkpoint: the error names the tensor, and the
// checkpoint on disk stays whole and loadable.
TEST_F(Learning, ACheckpointOfNonFiniteWeightsIsRefused) {
  const fs::path dir = fs::temp_directory_path() / "keypose_nan_model";
  fs::remove_all(dir);
  fs::copy(out_, dir);
  LoadedModel m = load_model(ctx(), dir);
  const auto before = fs::file_size(dir / "model.safetensors");
  auto state = m.model->state();
  std::vector<float> w = state[0].second.download();
  w[w.size() / 2] = std::numeric_limits<float>::quiet_NaN();
  state[0].second.upload(w);
  expect_error([&] { save_checkpoint(dir, *m.model, nullptr, m.info); }, {state[0].first, "nan", "diverged"});
  EXPECT_EQ(fs::file_size(dir / "model.safetensors"), before);
  LoadedModel again = load_model(ctx(), dir);
  for (float v : again.model->state()[0].second.download()) ASSERT_TRUE(std::isfinite(v));
  fs::remove_all(dir);
}

TEST_F(Learning, CorruptSafetensorsIsRefused) {
  const fs::path bad = fs::temp_directory_path() / "keypose_corrupt_model";
  fs::remove_all(bad);
  fs::copy(out_, bad);
  fs::resize_file(bad / "model.safetensors", fs::file_size(bad / "model.safetensors") / 2);
  expect_error([&] { load_model(ctx(), bad); }, {"model.safetensors", "truncated"});
  {
    std::ofstream f(bad / "model.safetensors", std::ios::binary | std::ios::trunc);
    f << "garbage that is not a safetensors file at all";
  }
  expect_error([&] { load_model(ctx(), bad); }, {"model.safetensors", "corrupt"});
  fs::remove(bad / "model.json");
  expect_error([&] { load_model(ctx(), bad); }, {"model.json", "missing"});
  fs::remove_all(bad);
}

TEST_F(Learning, CropOutsideTheImageAndAMismatchedCameraAreRefused) {
  LoadedModel m = load_model(ctx(), out_);
  const tod::Sequence s = tod::read_sequence(kData / "bottle_0/texture_5_pose_0");
  const tod::StereoImages im = tod::load_images(s, s.frames[0]);
  PredictRequest req{im.left, im.right, s.params.camera, {20, 15}};
  expect_error([&] { predict(ctx(), *m.model, m.info.config.model_camera, req); },
               {"the crop centre (20, 15) lies outside the 1280x720 image's range", "u from "});
  req.center = {640, 400};
  req.camera.resx = 640;
  req.camera.resy = 360;
  expect_error([&] { predict(ctx(), *m.model, m.info.config.model_camera, req); },
               {"640x360", "1280x720", "data_params"});
}

// The CPU recipe shrunk to seconds: for tests of the training loop's mechanics.
TrainConfig tiny_config() {
  TrainConfig c = load_config(kConfig).config;
  c.batch_size = 2;
  c.model.num_filters = 4;
  c.model.dilations = {1, 2};
  return c;
}

// The checkpoints in a and b hold the same weights, bit for bit.
void expect_same_weights(const TrainConfig& c, const fs::path& a, const fs::path& b) {
  KeyPoseModel ma(ctx(), model_spec(c, 2), 1), mb(ctx(), model_spec(c, 2), 1);
  load_weights(a, ma);
  load_weights(b, mb);
  const auto sa = ma.state(), sb = mb.state();
  for (std::size_t i = 0; i < sa.size(); ++i)
    EXPECT_EQ(sa[i].second.download(), sb[i].second.download()) << sa[i].first;
}

// Options of a run of `steps` steps on the sample into `out`, emptied first.
TrainOptions fresh_run(const fs::path& out, std::int64_t steps) {
  fs::remove_all(out);
  TrainOptions o;
  o.data = {kData};
  o.out = out;
  o.steps = steps;
  return o;
}

// Empties a and b, trains c for 6 steps into a; returns the options of that run.
TrainOptions unbroken_run(const TrainConfig& c, const fs::path& a, const fs::path& b) {
  fs::remove_all(b);
  TrainOptions o = fresh_run(a, 6);
  train(ctx(), c, o);
  return o;
}

TEST(Training, ResumingContinuesExactly) {
  TrainConfig c = tiny_config();
  const fs::path a = fs::temp_directory_path() / "keypose_resume_a", b = fs::temp_directory_path() / "keypose_resume_b";
  TrainOptions o = unbroken_run(c, a, b);
  o.out = b;
  o.steps = 3;
  train(ctx(), c, o);
  o.steps = 6;
  o.resume = true;
  const TrainResult r = train(ctx(), c, o);
  EXPECT_EQ(r.steps, 6);
  expect_same_weights(c, a, b);
  fs::remove_all(a);
  fs::remove_all(b);
}

// Watched data (--watch) is scored at every validation with its own baseline and never picks the
// checkpoint: the last step's watched MAE is what the saved checkpoint evaluates to on it, the
// baseline what the mean of the training targets scores there, and best/ is the step of least
// validation MAE. Validation uses jittered crops and watching the centroid crops, so the two
// differ. Mutations: best chosen by the watched MAE, or the watched data scored with validation's
// crops, fail here.
TEST(Training, WatchedDataIsScoredAtEachValidationAndPicksNoCheckpoint) {
  TrainConfig c = tiny_config();
  const fs::path out = fs::temp_directory_path() / "keypose_watch";
  TrainOptions o = fresh_run(out, 8);
  o.val = {kData};
  o.val_crops = kValCrops;
  o.val_every = 2;
  o.watch = {kData};
  train(ctx(), c, o);
  std::ifstream in(out / "train_log.jsonl");
  std::vector<std::int64_t> val_steps, watch_steps;
  double watch_base = NAN, last_watch = NAN, least = 1e300;
  std::int64_t least_step = -1;
  for (std::string line; std::getline(in, line);) {
    const auto j = nlohmann::json::parse(line);
    const std::int64_t step = j["step"].get<std::int64_t>();
    if (j.contains("validation")) {
      val_steps.push_back(step);
      const double v = j["validation"]["overall"]["mae_mm"].get<double>();
      if (v < least) std::tie(least, least_step) = std::pair{v, step};
    }
    if (j.contains("watch")) {
      watch_steps.push_back(step);
      last_watch = j["watch"]["overall"]["mae_mm"].get<double>();
      EXPECT_EQ(j["watch"]["overall"]["samples"].get<int>(), 3) << "one centroid crop per frame";
    }
    if (j.contains("watch_baseline")) watch_base = j["watch_baseline"]["overall"]["mae_mm"].get<double>();
  }
  EXPECT_EQ(val_steps, (std::vector<std::int64_t>{2, 4, 6, 8}));
  EXPECT_EQ(watch_steps, val_steps);
  const tod::Dataset d = tod::read_dataset({kData});
  EXPECT_NEAR(watch_base, evaluate_mean_baseline(d, d, c, 2).overall.mae_mm, 1e-9);
  LoadedModel m = load_model(ctx(), out);
  ASSERT_EQ(m.info.step, 8);
  EXPECT_NEAR(last_watch, evaluate(ctx(), *m.model, d, m.info.config, c.batch_size).overall.mae_mm, 1e-6 * last_watch);
  std::ifstream best(out / "best" / "best.json");
  EXPECT_EQ(nlohmann::json::parse(best)["step"].get<std::int64_t>(), least_step);
  // Without validation there is no step to score it at.
  TrainOptions bad = fresh_run(out, 2);
  bad.watch = {kData};
  expect_error([&] { train(ctx(), c, bad); }, {"--watch", "validation data"});
  fs::remove_all(out);
}

// A learning rate of 1e30 blows the weights up at the first update: the run stops at the next
// step with the loss terms in the message and the last checkpoint written (or that there is none).
TEST(Training, DivergenceStopsWithTheStepTheLossTermsAndTheLastCheckpoint) {
  TrainConfig c = tiny_config();
  c.learning_rate = {100, 200, 1e30};
  const fs::path out = fs::temp_directory_path() / "keypose_diverge";
  TrainOptions o = fresh_run(out, 4);
  o.checkpoint_every = 100;
  expect_error([&] { train(ctx(), c, o); },
               {"training diverged at step 2", "keypoints", "locality", "No checkpoint was written yet"});
  EXPECT_FALSE(fs::exists(out / "model.safetensors"));
  // With a checkpoint after every step, the message names the last one written.
  o.checkpoint_every = 1;
  expect_error([&] { train(ctx(), c, o); }, {"training diverged at step 2", "checkpoint written is step 1"});
  fs::remove_all(out);
}

// The memory a step needs, measured at batch 1 and 2 and extrapolated, predicts the peak of a
// real step at batch 6 (within the pool's alignment); a batch over the device's memory fails
// before the first step with the sizes and the largest batch that fits.
TEST(Training, StepMemoryPredictsARealStepAndAnOversizedBatchFailsFirst) {
  TrainConfig c = tiny_config();
  const ModelSpec spec = model_spec(c, 2);
  KeyPoseModel model(ctx(), spec, 1);
  const auto perms = tod::symmetric_permutations(2, c.model.sym);
  std::vector<std::vector<float>> before;
  for (const auto& [name, t] : model.state()) before.push_back(t.download());
  const StepMemory m = measure_step_memory(ctx(), model, spec, c, perms);
  for (std::size_t i = 0; i < before.size(); ++i)
    EXPECT_EQ(model.state()[i].second.download(), before[i]) << model.state()[i].first << " changed by the measurement";
  EXPECT_GT(m.per_sample_bytes, 0u);
  EXPECT_GT(m.fixed_bytes, 0u);
  // A real step at batch 6 on the sample's data peaks where the estimate says.
  c.batch_size = 6;
  const fs::path out = fs::temp_directory_path() / "keypose_step_memory";
  TrainOptions o = fresh_run(out, 1);
  ctx().reset_peak_memory();
  train(ctx(), c, o);
  const double peak = static_cast<double>(ctx().memory_stats().peak);
  EXPECT_NEAR(static_cast<double>(m.at(6)), peak, 0.15 * peak) << "estimate " << m.at(6) << ", measured " << peak;
  // An oversized batch: refused before any step runs or any checkpoint is written.
  c.batch_size = 1000000;
  int steps = 0;
  TrainCallbacks cb;
  cb.step = [&](const TrainProgress&) { ++steps; };
  fs::remove_all(out);
  expect_error([&] { train(ctx(), c, o, cb); },
               {"batch 1000000 needs about", "MiB per sample and", ctx().info().name, "use a batch of at most"});
  EXPECT_EQ(steps, 0);
  EXPECT_FALSE(fs::exists(out / "model.safetensors"));
  fs::remove_all(out);
}

TEST(Training, ABatchOverTheDeviceMemoryNamesTheSizesAndTheBatchThatFits) {
  const StepMemory m{10u << 20, 3u << 20};
  EXPECT_NO_THROW(check_batch_fits(m, 18, 64u << 20, "gpu"));
  test::expect_error_exactly([&] { check_batch_fits(m, 100, 64u << 20, "gpu"); },
                             "batch 100 needs about 310.0 MiB of device memory (3.0 MiB per sample and 10.0 MiB for "
                             "the model), gpu has 64.0 MiB; use a batch of at most 18 (batch_size), or a device with "
                             "more memory");
  test::expect_error_exactly([&] { check_batch_fits(m, 1, 8u << 20, "gpu"); },
                             "batch 1 needs about 13.0 MiB of device memory (3.0 MiB per sample and 10.0 MiB for the "
                             "model), gpu has 8.0 MiB; not even one sample fits: use a smaller model or crop, or a "
                             "device with more memory");
}

// A stop request (what SIGINT and SIGTERM raise in `keypose train`) ends the run after the running
// step with its checkpoint written, and --resume from there ends with the weights of an unbroken
// run, bit for bit.
TEST(Training, AStopRequestCheckpointsItsStepAndResumesExactly) {
  TrainConfig c = tiny_config();
  const fs::path a = fs::temp_directory_path() / "keypose_stop_a", b = fs::temp_directory_path() / "keypose_stop_b";
  TrainOptions o = unbroken_run(c, a, b);
  std::atomic<bool> stop{false};
  o.out = b;
  o.stop = &stop;
  TrainCallbacks cb;
  cb.step = [&](const TrainProgress& p) {
    if (p.step == 2) stop.store(true);
  };
  const TrainResult stopped = train(ctx(), c, o, cb);
  EXPECT_TRUE(stopped.interrupted);
  EXPECT_EQ(stopped.steps, 2);
  EXPECT_EQ(read_checkpoint_info(b).step, 2);
  stop.store(false);
  o.resume = true;
  const TrainResult r = train(ctx(), c, o);
  EXPECT_FALSE(r.interrupted);
  EXPECT_EQ(r.steps, 6);
  expect_same_weights(c, a, b);
  fs::remove_all(a);
  fs::remove_all(b);
}

}  // namespace
}  // namespace kp
