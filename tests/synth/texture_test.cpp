// A mat's tone (texture.h MatTone): the pattern kept at its contrast about the tone's level,
// checked against the untoned pattern's own statistics, for every family, and the board printed
// in it.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "synth/scene.h"
#include "synth/texture.h"
#include "tests/expect_error.h"

namespace kp::synth {
namespace {

TEST(Texture, AToneKeepsItsShareOfThePatternAboutItsLevel) {
  const MatTone tone{0.3, {40, 55, 70}};
  for (const auto& name : texture_names()) {
    const cv::Mat plain = make_texture(name, 160, 120, 7), toned = make_texture(name, 160, 120, 7, tone);
    cv::Scalar m0, s0, m, s;
    cv::meanStdDev(plain, m0, s0);
    cv::meanStdDev(toned, m, s);
    for (int c = 0; c < 3; ++c) {
      // Rounding to 8 bits moves each pixel by at most half a level (the sd by up to half a level).
      EXPECT_NEAR(m[c], tone.contrast * m0[c] + (1 - tone.contrast) * tone.level[c], 0.51) << name << " channel " << c;
      EXPECT_NEAR(s[c], tone.contrast * s0[c], 0.5 + 0.02 * s0[c]) << name << " channel " << c;
    }
    EXPECT_EQ(cv::norm(make_texture(name, 160, 120, 7, MatTone{}), plain, cv::NORM_INF), 0) << name;
  }
}

// The board prints its mat in the tone given: a tone of no contrast over black blackens the
// texture region and nothing else (the tags and the white border stay as they were).
TEST(Texture, TheBoardPrintsItsMatInItsTone) {
  const Board b = default_board();
  const double mpp = 0.0005;
  const cv::Mat plain = Scene::print_board(b, "pebbles", 3, mpp),
                black = Scene::print_board(b, "pebbles", 3, mpp, {0, {0, 0, 0}});
  ASSERT_EQ(plain.size(), black.size());
  cv::Mat diff, grey;
  cv::absdiff(plain, black, diff);
  cv::cvtColor(diff, grey, cv::COLOR_BGR2GRAY);
  const double region =
      (b.texture_region[2] - b.texture_region[0]) * (b.texture_region[3] - b.texture_region[1]) / (mpp * mpp);
  EXPECT_NEAR(cv::countNonZero(grey), region, 0.02 * region) << "pixels changed against the texture region's area";
  // Where it changed, it is black.
  cv::Mat changed = grey > 0, black_grey;
  cv::cvtColor(black, black_grey, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(cv::countNonZero(black_grey & changed), 0);
}

TEST(Texture, BadTonesAreRefused) {
  test::expect_error([] { make_texture("wood", 8, 8, 1, {1.5, {0, 0, 0}}); }, {"contrast 1.5 must be 0..1"});
  test::expect_error([] { make_texture("wood", 8, 8, 1, {0.5, {10, 300, 10}}); }, {"level 300 must be 0..255"});
}

}  // namespace
}  // namespace kp::synth
