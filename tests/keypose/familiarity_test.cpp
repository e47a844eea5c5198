// The familiarity check's statistics (keypose/familiarity.h) on crops drawn from a known
// distribution: fresh draws from it pass, a draw that is ordinary channel by channel but not in
// how the channels go together is flagged (the full covariance, not the diagonal), the mirror
// threshold sits at 1.1 x the 99.5th percentile, and the file round-trips.
#include "keypose/familiarity.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "tests/expect_error.h"

namespace kp {
namespace {

using test::expect_error;

// Two layers: layer 0 has two channels correlated 0.95 and a third independent one; layer 1
// four independent channels. Mirror disagreements uniform on [0, 10) px.
struct Draws {
  std::mt19937 rng{7};
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform{0, 10};
  FamiliarityMeasure next() {
    const double a = normal(rng), b = normal(rng);
    FamiliarityMeasure m;
    m.layer_means.push_back(
        {static_cast<float>(1 + a), static_cast<float>(1 + 0.95 * a + 0.312 * b), static_cast<float>(2 * normal(rng))});
    m.layer_means.push_back({});
    for (int c = 0; c < 4; ++c) m.layer_means.back().push_back(static_cast<float>(normal(rng) - 3));
    m.mirror_px = uniform(rng);
    return m;
  }
  std::vector<FamiliarityMeasure> many(int n) {
    std::vector<FamiliarityMeasure> v;
    for (int i = 0; i < n; ++i) v.push_back(next());
    return v;
  }
};

TEST(Familiarity, FreshDrawsPassAndJointlyUnusualOnesAreFlagged) {
  Draws d;
  const FamiliarityModel f = FamiliarityModel::fit(d.many(600), "test", 5);
  int flagged = 0;
  for (const auto& m : d.many(1000)) flagged += f.score(m).features > 1;
  EXPECT_LE(flagged, 10) << "of 1000 fresh draws";  // the margin over the 99.5th percentile: few
  // 2 sd up on channel 0 and 2 sd down on channel 1: each channel ordinary, together 7.4 sd from
  // the mean under the shrunk covariance (correlation 0.95 shrunk to 0.86), 1.65 x the limit of
  // 4.5; the diagonal alone would give 2.8 sd, 0.63 x.
  FamiliarityMeasure odd = d.next();
  odd.layer_means[0][0] = 3.0f;
  odd.layer_means[0][1] = -1.0f;
  odd.layer_means[0][2] = 0.0f;
  EXPECT_GT(f.score(odd).features, 1.3);
  // Far off in the second layer only: the largest over the layers.
  FamiliarityMeasure shifted = d.next();
  for (auto& v : shifted.layer_means[1]) v += 3;
  EXPECT_GT(f.score(shifted).features, 1.5);
  EXPECT_TRUE(f.score(shifted).unfamiliar());
}

TEST(Familiarity, MirrorThresholdIsAMarginOverTheTrainingTail) {
  Draws d;
  const FamiliarityModel f = FamiliarityModel::fit(d.many(2000), "test", 5);
  FamiliarityMeasure m = d.next();
  m.layer_means = d.next().layer_means;
  // Uniform on [0, 10): the 99.5th percentile is about 9.95 px, the limit about 10.9 px.
  m.mirror_px = 10.5;
  EXPECT_LT(*f.score(m).mirror, 1.0);
  EXPECT_GT(*f.score(m).mirror, 0.9);
  m.mirror_px = 11.5;
  EXPECT_GT(*f.score(m).mirror, 1.0);
  m.mirror_px.reset();  // not measured (the mirror image's crop left the image)
  EXPECT_FALSE(f.score(m).mirror.has_value());
}

TEST(Familiarity, FileRoundTripsAndScoresTheSame) {
  Draws d;
  const FamiliarityModel f = FamiliarityModel::fit(d.many(300), "300 test crops", 42);
  const auto dir = std::filesystem::temp_directory_path() / "keypose_familiarity_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  EXPECT_FALSE(FamiliarityModel::read(dir).has_value());
  f.write(dir);
  const auto back = FamiliarityModel::read(dir);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->step(), 42);
  EXPECT_EQ(back->samples(), 300);
  for (const auto& m : d.many(20)) {
    EXPECT_NEAR(back->score(m).features, f.score(m).features, 1e-9);
    EXPECT_NEAR(*back->score(m).mirror, *f.score(m).mirror, 1e-12);
  }
  std::ofstream(dir / FamiliarityModel::kFile) << R"({"format": "keypose-familiarity", "layers": 3})";
  expect_error([&] { FamiliarityModel::read(dir); }, {(dir / FamiliarityModel::kFile).string()});
  std::filesystem::remove_all(dir);
}

TEST(Familiarity, RefusesTooFewOrMismatchedMeasurements) {
  Draws d;
  expect_error([&] { FamiliarityModel::fit(d.many(FamiliarityModel::kMinCrops - 1), "x", 0); },
               {"39 training crops", "at least 40"});
  auto uneven = d.many(50);
  uneven[7].layer_means.pop_back();
  expect_error([&] { FamiliarityModel::fit(uneven, "x", 0); }, {"1 and 2 layers"});
  const FamiliarityModel f = FamiliarityModel::fit(d.many(50), "x", 0);
  FamiliarityMeasure narrow = d.next();
  narrow.layer_means[1].pop_back();
  expect_error([&] { f.score(narrow); }, {"layer 1 has 3 channels"});
}

}  // namespace
}  // namespace kp
