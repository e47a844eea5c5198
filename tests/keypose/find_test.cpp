// The finder (keypose/find.h): the search over probability logits against positions written
// here (two keypoints' peaks, flat maps, two objects), and the whole path, a pair through the
// network to a found centre in the original image, with a model whose weights are set by hand so
// that its logits are the left image's brightness: a bright spot is found where it was drawn,
// through the resize to the model camera and the crop offset; a pair without it is not found.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "keypose/find.h"
#include "tests/expect_error.h"

namespace kp {
namespace {

using test::expect_error;

Context& ctx() {
  static Context c(ContextOptions{.poison_new_tensors = true});
  return c;
}

ModelSpec small_spec() {
  TrainConfig cfg;
  cfg.model.num_filters = 4;
  cfg.model.use_regress = false;
  cfg.model.dilations = {1, 2, 1};
  cfg.model.crop_width = 96;
  cfg.model.crop_height = 80;
  cfg.model.crop_offset = 42;
  return model_spec(cfg, 2);
}

// Logits [2, h, w] of the search image: each keypoint a sharp peak at its (u, v) of the model
// image (search x = u - offset), `height` above a flat floor.
std::vector<float> peaks(int w, int h, int offset, const std::vector<std::vector<Eigen::Vector2d>>& objects,
                         float height = 16) {
  std::vector<float> l(std::size_t(2) * w * h, 0.0f);
  for (const auto& kps : objects)
    for (int k = 0; k < 2; ++k)
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const double du = x + offset - kps[k].x(), dv = y - kps[k].y();
          float& v = l[(std::size_t(k) * h + y) * w + x];
          v = std::max(v, static_cast<float>(height * std::exp(-(du * du + dv * dv) / (2 * 2.0 * 2.0))));
        }
  return l;
}

TEST(Find, TheCropGoesToTheKeypointsCentroid) {
  const ModelSpec spec = small_spec();
  const int W = 378, H = 212, sw = W - spec.crop_offset;
  const std::vector<Eigen::Vector2d> bottle{{200.3, 90.6}, {204.1, 131.2}};
  const std::vector<float> l = peaks(sw, H, spec.crop_offset, {bottle});
  const PairSearch s = search_logits(l.data(), 2, sw, H, spec, W, {});
  ASSERT_EQ(s.found.size(), 1u);
  EXPECT_NEAR(s.found[0].center_model.x(), 202.2, 0.5);
  EXPECT_NEAR(s.found[0].center_model.y(), 110.9, 0.5);
  EXPECT_GT(s.found[0].score, 0.9);
  EXPECT_EQ(s.heat.size(), cv::Size(W, H));
  cv::Point top;
  cv::minMaxLoc(s.heat, nullptr, nullptr, nullptr, &top);
  EXPECT_LT(std::min(std::hypot(top.x - 200.3, top.y - 90.6), std::hypot(top.x - 204.1, top.y - 131.2)), 1.5)
      << "the heat map is drawn on the model image, the offset added back";
}

TEST(Find, FlatMapsAreNotFound) {
  const ModelSpec spec = small_spec();
  const int W = 378, H = 212, sw = W - spec.crop_offset;
  const std::vector<float> flat(std::size_t(2) * sw * H, 0.25f);
  const PairSearch s = search_logits(flat.data(), 2, sw, H, spec, W, {});
  EXPECT_TRUE(s.found.empty());
  // The best crop of a uniform map holds its share of the pixels.
  EXPECT_NEAR(s.best.score, double(spec.crop_width) * spec.crop_height / (double(sw) * H), 1e-6);
  FindOptions any;
  any.min_score = 0;
  EXPECT_EQ(search_logits(flat.data(), 2, sw, H, spec, W, any).found.size(), 1u) << "min_score 0 takes anything";
}

TEST(Find, AllFindsEachObjectOnce) {
  const ModelSpec spec = small_spec();
  const int W = 378, H = 212, sw = W - spec.crop_offset;
  const std::vector<float> l = peaks(sw, H, spec.crop_offset, {{{120, 80}, {122, 120}}, {{290, 90}, {288, 130}}});
  FindOptions o;
  o.all = true;
  o.min_score = 0.3;  // two objects share the probability
  const PairSearch s = search_logits(l.data(), 2, sw, H, spec, W, o);
  ASSERT_EQ(s.found.size(), 2u);
  std::vector<double> us{s.found[0].center_model.x(), s.found[1].center_model.x()};
  std::sort(us.begin(), us.end());
  EXPECT_NEAR(us[0], 121, 0.5);
  EXPECT_NEAR(us[1], 289, 0.5);
  EXPECT_EQ(search_logits(l.data(), 2, sw, H, spec, W, {}).found.size(), 0u)
      << "without --all, the best alone; under the default score when two share it";
  o.max_objects = 1;
  EXPECT_EQ(search_logits(l.data(), 2, sw, H, spec, W, o).found.size(), 1u);
}

TEST(Find, BadOptionsAndModelsAreRefused) {
  const ModelSpec spec = small_spec();
  const std::vector<float> l(std::size_t(2) * 336 * 212, 0.0f);
  FindOptions o;
  o.min_score = 1.5;
  expect_error([&] { search_logits(l.data(), 2, 336, 212, spec, 378, o); }, {"minimum score 1.5", "0..1"});
  expect_error([&] { search_logits(l.data(), 2, 300, 212, spec, 378, {}); }, {"300 px wide", "378 px model image"});
  TrainConfig cfg;
  cfg.model.num_filters = 4;
  cfg.model.use_regress = true;
  KeyPoseModel regression(ctx(), model_spec(cfg, 2), 1);
  Tape tape;
  tape.set_enabled(false);
  expect_error(
      [&] {
        regression.search_logits(tape, make_var(Tensor::zeros(ctx(), {1, 6, 212, 336})));
      },
      {"regression head", "give a box or a centre"});
}

// Weights set so that every logit is 5 x the left image's normalised red (the trunk passes
// channel 0 through, the head reads it): the brightest spot is the object.
void make_brightness_model(KeyPoseModel& m) {
  for (auto& [name, t] : m.state()) {
    std::vector<float> v(static_cast<std::size_t>(t.numel()), 0.0f);
    if (name.find("running_var") != std::string::npos) std::fill(v.begin(), v.end(), 1.0f);
    const bool trunk = name.rfind("trunk.", 0) == 0 && name.find(".conv.weight") != std::string::npos;
    const bool prob = name == "head.prob.conv.weight";
    if (trunk || prob) {  // [cout, cin, 3, 3]: the centre tap from input channel 0
      const std::int64_t cout = t.dim(0), cin = t.dim(1);
      for (std::int64_t o = 0; o < (prob ? cout : 1); ++o) v[std::size_t((o * cin + 0) * 9 + 4)] = prob ? 5.0f : 1.0f;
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

}  // namespace
}  // namespace kp
