// The finder (keypose/find.h): the search over finder's maps against positions written here (a
// noisy peak, a low one, one at the image's edge, two objects), and the whole path, a pair through
// the network to a found centre in the original image, with a model whose weights are set by hand
// so that its finder's map and its keypoint logits are the left image's brightness: a bright spot
// is found where it was drawn, through the resize to the model camera, the crop offset and the
// refinement at the predicted keypoints; a pair without it is not found.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <random>

#include "keypose/checkpoint.h"
#include "keypose/find.h"
#include "keypose/predictor.h"
#include "tests/expect_error.h"

namespace kp {
namespace {

using test::expect_error;
namespace fs = std::filesystem;

Context& ctx() {
  static Context c(ContextOptions{.poison_new_tensors = true});
  return c;
}

TrainConfig small_config() {
  TrainConfig cfg;
  cfg.model.num_filters = 4;
  cfg.model.use_regress = false;
  cfg.model.dilations = {1, 2, 1};
  cfg.model.crop_width = 96;
  cfg.model.crop_height = 80;
  cfg.model.crop_offset = 42;
  cfg.model.loss_find = 1;
  cfg.model_camera = {378, 212, 200};
  return cfg;
}
ModelSpec small_spec() { return model_spec(small_config(), 2); }

// The finder's map [h, w] of the search image: a Gaussian peak of `height` (sigma 8 px, as
// trained) at each object's centre (u, v) of the model image (search x = u - offset).
std::vector<float> peaks(int w, int h, int offset, const std::vector<Eigen::Vector2d>& centres, float height = 1) {
  std::vector<float> m(std::size_t(w) * h, 0.0f);
  for (const auto& c : centres)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const double du = x + offset - c.x(), dv = y - c.y();
        float& v = m[std::size_t(y) * w + x];
        v = std::max(v, static_cast<float>(height * std::exp(-(du * du + dv * dv) / (2 * 8.0 * 8.0))));
      }
  return m;
}

TEST(Find, TheCropGoesToTheMapsPeak) {
  const ModelSpec spec = small_spec();
  const int W = 378, H = 212, sw = W - spec.crop_offset;
  std::vector<float> m = peaks(sw, H, spec.crop_offset, {{202.3, 110.6}});
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> noise(-0.05f, 0.05f);
  for (auto& v : m) v += noise(rng);  // a trained map is not clean
  const PairSearch s = search_map(m.data(), sw, H, spec, W, {});
  ASSERT_EQ(s.found.size(), 1u);
  EXPECT_NEAR(s.found[0].center_model.x(), 202.3, 0.5);
  EXPECT_NEAR(s.found[0].center_model.y(), 110.6, 0.5);
  EXPECT_NEAR(s.found[0].score, 1.0, 0.06);
  EXPECT_EQ(s.heat.size(), cv::Size(W, H));
  cv::Point top;
  cv::minMaxLoc(s.heat, nullptr, nullptr, nullptr, &top);
  EXPECT_LT(std::hypot(top.x - 202.3, top.y - 110.6), 1.5)
      << "the heat map is drawn on the model image, the offset added back";
}

TEST(Find, ALowMapIsNotFound) {
  const ModelSpec spec = small_spec();
  const int W = 378, H = 212, sw = W - spec.crop_offset;
  const std::vector<float> m = peaks(sw, H, spec.crop_offset, {{202.3, 110.6}}, 0.3f);
  const PairSearch s = search_map(m.data(), sw, H, spec, W, {});
  EXPECT_TRUE(s.found.empty());
  EXPECT_NEAR(s.best.score, 0.3, 0.01);
  EXPECT_NEAR(s.best.center_model.x(), 202.3, 0.5) << "the best place is said even when turned down";
  FindOptions any;
  any.min_score = 0.25;
  EXPECT_EQ(search_map(m.data(), sw, H, spec, W, any).found.size(), 1u);
}

TEST(Find, APeakWhereNoCropFitsIsNotTaken) {
  // The crop cannot be centred 10 px from the image's edge: the object there is found at the
  // nearest centre a crop can have, and a peak the crop offset's strip hides is not seen.
  const ModelSpec spec = small_spec();
  const int W = 378, H = 212, sw = W - spec.crop_offset;
  const std::vector<float> m = peaks(sw, H, spec.crop_offset, {{250, 10}});
  const PairSearch s = search_map(m.data(), sw, H, spec, W, {});
  ASSERT_EQ(s.best.score > 0, true);
  EXPECT_NEAR(s.best.center_model.y(), spec.crop_height / 2.0, 1.0);
  EXPECT_NEAR(s.best.center_model.x(), 250, 1.0);
}

TEST(Find, AllFindsEachObjectOnce) {
  const ModelSpec spec = small_spec();
  const int W = 378, H = 212, sw = W - spec.crop_offset;
  const std::vector<float> m = peaks(sw, H, spec.crop_offset, {{121, 100}, {289, 110}});
  FindOptions o;
  o.all = true;
  const PairSearch s = search_map(m.data(), sw, H, spec, W, o);
  ASSERT_EQ(s.found.size(), 2u);
  std::vector<double> us{s.found[0].center_model.x(), s.found[1].center_model.x()};
  std::sort(us.begin(), us.end());
  EXPECT_NEAR(us[0], 121, 0.5);
  EXPECT_NEAR(us[1], 289, 0.5);
  EXPECT_EQ(search_map(m.data(), sw, H, spec, W, {}).found.size(), 1u) << "without --all, the best alone";
  o.max_objects = 1;
  EXPECT_EQ(search_map(m.data(), sw, H, spec, W, o).found.size(), 1u);
}

// A mask map (find_target: mask) marks the object's pixels: its centre is the blob's centroid,
// not its brightest pixel (drawn here at one end of a bottle-shaped ellipse), and --all takes each
// blob once, however long it is.
TEST(Find, AMaskMapsObjectIsCentredOnItsBlob) {
  ModelSpec spec = small_spec();
  spec.find_mask = true;
  const int W = 378, H = 212, sw = W - spec.crop_offset;
  cv::Mat map = cv::Mat::zeros(H, sw, CV_32F);
  const cv::Point2d a(150.4 - spec.crop_offset, 96.7), b(290 - spec.crop_offset, 120);  // search-image px
  cv::ellipse(map, cv::RotatedRect(a, cv::Size2f(16, 60), 0), cv::Scalar(0.8), cv::FILLED);
  cv::ellipse(map, cv::RotatedRect(b, cv::Size2f(50, 20), 0), cv::Scalar(0.7), cv::FILLED);
  cv::circle(map, cv::Point(static_cast<int>(a.x), static_cast<int>(a.y) - 25), 2, cv::Scalar(0.95), cv::FILLED);
  cv::Mat noise(map.size(), CV_32F);
  cv::randu(noise, -0.05, 0.05);
  map += noise;
  const PairSearch s = search_map(map.ptr<float>(), sw, H, spec, W, {});
  ASSERT_EQ(s.found.size(), 1u);
  EXPECT_NEAR(s.found[0].center_model.x(), 150.4, 1.0);
  EXPECT_NEAR(s.found[0].center_model.y(), 96.7, 1.5) << "the blob's centre, not its brightest pixel 25 px up";
  EXPECT_NEAR(s.found[0].score, 0.95, 0.06);
  FindOptions o;
  o.all = true;
  const PairSearch all = search_map(map.ptr<float>(), sw, H, spec, W, o);
  ASSERT_EQ(all.found.size(), 2u) << "each blob once";
  EXPECT_NEAR(all.found[1].center_model.x(), 290, 1.0);
  EXPECT_NEAR(all.found[1].center_model.y(), 120, 1.0);
  spec.find_mask = false;  // the peak's search stays near the brightest pixel
  EXPECT_GT(std::abs(search_map(map.ptr<float>(), sw, H, spec, W, {}).found[0].center_model.y() - 96.7), 10);
}

TEST(Find, BadOptionsAndModelsAreRefused) {
  const ModelSpec spec = small_spec();
  const std::vector<float> m(std::size_t(336) * 212, 0.0f);
  FindOptions o;
  o.min_score = 1.5;
  expect_error([&] { search_map(m.data(), 336, 212, spec, 378, o); }, {"minimum score 1.5", "0..1"});
  o = {};
  o.refine = -1;
  expect_error([&] { search_map(m.data(), 336, 212, spec, 378, o); }, {"-1 refinement steps"});
  expect_error([&] { search_map(m.data(), 300, 212, spec, 378, {}); }, {"300 px wide", "378 px model image"});
  TrainConfig cfg;
  cfg.model.num_filters = 4;
  cfg.model.use_regress = false;
  KeyPoseModel without(ctx(), model_spec(cfg, 2), 1);
  Tape tape;
  tape.set_enabled(false);
  expect_error(
      [&] {
        without.search_map(tape, make_var(Tensor::zeros(ctx(), {1, 6, 212, 336})), {0, 0, 212, 336});
      },
      {"no finder's head", "loss_find", "give a box or a centre"});
  cfg.model.use_regress = true;
  cfg.model.loss_find = 1;
  expect_error([&] { KeyPoseModel(ctx(), model_spec(cfg, 2), 1); }, {"finder's head", "regression head"});
}

// The search computes each layer on the window the next one reads: the map there is the whole
// image's pass's, at the image's edges too (a window that touches them, one in the middle); the
// finder's head is a trained part of the model (in its state, its map in a training forward).
TEST(Find, TheWindowedSearchIsTheWholeImagesPass) {
  const ModelSpec spec = small_spec();
  KeyPoseModel m(ctx(), spec, 3);
  const std::int64_t n = 2, h = 90, w = 130;
  std::mt19937 rng(6);
  std::normal_distribution<float> nd;
  std::vector<float> planes(std::size_t(n * 6 * h * w));
  for (auto& v : planes) v = nd(rng);
  Tape tape;
  tape.set_enabled(false);
  const Var images = make_var(Tensor::from(ctx(), {n, 6, h, w}, planes));
  const std::vector<float> whole = m.search_map(tape, images, {0, 0, h, w})->value.download();
  for (const ops::Window& where :
       {ops::Window{0, 0, 30, 41}, ops::Window{37, 52, 20, 33}, ops::Window{60, 97, 30, 33}}) {
    const Var got = m.search_map(tape, images, where);
    ASSERT_EQ(got->value.shape(), Shape({n, 1, where.h, where.w}));
    const std::vector<float> g = got->value.download();
    double worst = 0;
    for (std::int64_t b = 0; b < n; ++b)
      for (std::int64_t y = 0; y < where.h; ++y)
        for (std::int64_t x = 0; x < where.w; ++x)
          worst = std::max<double>(worst, std::abs(g[std::size_t((b * where.h + y) * where.w + x)] -
                                                   whole[std::size_t((b * h + where.top + y) * w + where.left + x)]));
    EXPECT_LT(worst, 1e-5) << "window " << where.h << "x" << where.w << " at " << where.top << ", " << where.left;
  }
  expect_error([&] { m.search_map(tape, images, {80, 0, 20, 10}); }, {"not inside the 90x130 image"});
  bool in_state = false;
  for (const auto& [name, t] : m.state()) in_state = in_state || name == "head.find.2.conv.weight";
  EXPECT_TRUE(in_state);
  Tape training;
  std::vector<float> crop(std::size_t(2 * 6 * spec.crop_height * spec.crop_width));
  for (auto& v : crop) v = nd(rng);
  const auto out =
      m.forward(training, make_var(Tensor::from(ctx(), {2, 6, spec.crop_height, spec.crop_width}, crop)), true);
  ASSERT_TRUE(out.find);
  EXPECT_EQ(out.find->value.shape(), Shape({2, 1, spec.crop_height, spec.crop_width}));
  for (float v : out.find->value.download()) ASSERT_TRUE(std::isfinite(v));
}

// Weights set so that every keypoint logit is 5 x the left image's normalised red and the
// finder's map half of it (the trunk and the finder's first layer pass channel 0 through, the
// heads read it): the brightest
// spot is the object (white: 2.25 normalised, so a map of 1.1; the grey around it: 0).
void make_brightness_model(KeyPoseModel& m) {
  for (auto& [name, t] : m.state()) {
    std::vector<float> v(static_cast<std::size_t>(t.numel()), 0.0f);
    if (name.find("running_var") != std::string::npos) std::fill(v.begin(), v.end(), 1.0f);
    const bool trunk = (name.rfind("trunk.", 0) == 0 || name.rfind("head.find.1.", 0) == 0) &&
                       name.find(".conv.weight") != std::string::npos;
    const bool prob = name == "head.prob.conv.weight", find = name == "head.find.2.conv.weight";
    if (trunk || prob || find) {  // [cout, cin, 3, 3]: the centre tap from input channel 0
      const std::int64_t cout = t.dim(0), cin = t.dim(1);
      for (std::int64_t o = 0; o < (prob ? cout : 1); ++o)
        v[std::size_t((o * cin + 0) * 9 + 4)] = prob ? 5.0f : find ? 0.5f : 1.0f;
    }
    t.upload(v);
  }
}

TEST(Find, AModelFindsTheSpotWhereThePairShowsIt) {
  const ModelSpec spec = small_spec();
  KeyPoseModel m(ctx(), spec, 1);
  make_brightness_model(m);
  const tod::ModelCamera mc{378, 212, 200};
  const tod::CameraModel camera{675.6, 675.6, 639.5, 359.5, 0.12, 1280, 720};  // the sample's: scale 0.296
  cv::Mat left(720, 1280, CV_8UC3, cv::Scalar(70, 70, 70)), right = left.clone();
  const cv::Point2d spot(700.0, 380.0);
  cv::circle(left, spot, 12, cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA);
  cv::circle(right, spot - cv::Point2d(60, 0), 12, cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA);
  const cv::Mat empty(720, 1280, CV_8UC3, cv::Scalar(70, 70, 70));
  const std::vector<PredictRequest> pairs{{left, right, camera, {0, 0}}, {empty, empty.clone(), camera, {0, 0}}};
  const std::vector<PairFinding> f = find_and_predict(ctx(), m, mc, pairs, {}, {0}, nullptr, nullptr, false);
  ASSERT_EQ(f.size(), 2u);
  ASSERT_EQ(f[0].search.found.size(), 1u) << "best score " << f[0].search.best.score;
  EXPECT_NEAR(f[0].search.found[0].center.x(), spot.x, 3.5);  // a model pixel is 3.4 image px
  EXPECT_NEAR(f[0].search.found[0].center.y(), spot.y, 3.5);
  ASSERT_EQ(f[0].predictions.size(), 1u);
  EXPECT_NEAR(f[0].predictions[0].crop_in_image.x + f[0].predictions[0].crop_in_image.width -
                  spec.crop_height / 2.0 / f[0].search.plan.scale,
              spot.x, 4.0)
      << "the crop is placed at the found centre as predict places it";
  EXPECT_TRUE(f[1].search.found.empty()) << "score " << f[1].search.best.score;
  EXPECT_TRUE(f[1].predictions.empty());
  EXPECT_GT(f[0].search.device_ms, 0.0);
}

// A batch that mixes pairs at their centres with searched ones (Predictor::predict_or_find, the
// tool's batch mode and the Python module's): each outcome is what predict or find gives for that
// pair alone, in the pairs' order; the flags must match the pairs.
TEST(Find, AMixedBatchGivesEachPairWhatItsOwnCallGives) {
  const fs::path dir = fs::temp_directory_path() / "keypose_mixed_batch_model";
  fs::remove_all(dir);
  {
    const TrainConfig cfg = small_config();
    KeyPoseModel m(ctx(), model_spec(cfg, 2), 1);
    make_brightness_model(m);
    save_checkpoint(dir, m, nullptr, Checkpoint{0, cfg, m.spec()});
  }
  Predictor predictor(dir, {.check_familiarity = false});
  const tod::CameraModel camera{675.6, 675.6, 639.5, 359.5, 0.12, 1280, 720};
  cv::Mat left(720, 1280, CV_8UC3, cv::Scalar(70, 70, 70)), right = left.clone();
  cv::circle(left, cv::Point(700, 380), 12, cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA);
  cv::circle(right, cv::Point(640, 380), 12, cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA);
  const cv::Mat empty(720, 1280, CV_8UC3, cv::Scalar(70, 70, 70));
  const std::vector<PredictRequest> pairs{{left, right, camera, {690, 390}},
                                          {left, right, camera, {0, 0}},
                                          {empty, empty.clone(), camera, {0, 0}},
                                          {left, right, camera, {720, 370}}};
  std::vector<PairOutcome> out = predictor.predict_or_find(pairs, {false, true, true, false});
  ASSERT_EQ(out.size(), 4u);
  for (std::size_t i : {0u, 3u}) {
    ASSERT_TRUE(out[i].at_centre && !out[i].finding) << "pair " << i;
    const Prediction alone = predictor.predict(pairs[i]);
    ASSERT_EQ(out[i].prediction()->keypoints.size(), alone.keypoints.size());
    for (std::size_t k = 0; k < alone.keypoints.size(); ++k)
      EXPECT_LT((out[i].prediction()->keypoints[k].uvd_image - alone.keypoints[k].uvd_image).norm(), 1e-3)
          << "pair " << i << " keypoint " << k;
  }
  ASSERT_TRUE(out[1].finding && !out[1].at_centre);
  const PairFinding alone = predictor.find(pairs[1]);
  ASSERT_EQ(out[1].finding->search.found.size(), alone.search.found.size());
  ASSERT_EQ(alone.search.found.size(), 1u);
  EXPECT_LT((out[1].finding->search.found[0].center - alone.search.found[0].center).norm(), 1e-3);
  ASSERT_NE(out[1].prediction(), nullptr);
  EXPECT_LT((out[1].prediction()->keypoints[0].uvd_image - alone.predictions[0].keypoints[0].uvd_image).norm(), 1e-3);
  ASSERT_TRUE(out[2].finding);
  EXPECT_EQ(out[2].prediction(), nullptr) << "the empty pair: nothing found";
  expect_error([&] { predictor.predict_or_find(pairs, {true, false}); }, {"2 search flags for 4 pairs"});
  fs::remove_all(dir);
}

}  // namespace
}  // namespace kp
