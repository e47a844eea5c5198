// The capture's look (corpus.h: `--scene booth`, and each instance's glass): past the table's edge
// the camera sees the floor at its depth; a lamp glows on its wall by its strength and fades with
// its radius; a hazy glass shows paler by its haze on the glass and nowhere else.
#include <gtest/gtest.h>

#include "synth/renderer.h"
#include "synth/texture.h"
#include "synth/trajectory.h"

namespace kp::synth {
namespace {

using V3 = Eigen::Vector3d;

// A scene with the object far out of view: only the board, the table, the floor and the walls.
Scene empty_scene() {
  Scene s;
  s.board = default_board();
  s.board_image = Scene::print_board(s.board, "wood", 1, s.metres_per_pixel);
  s.table = make_texture("noise", 64, 64, 2);
  s.object_to_world(0, 3) = 50;
  return s;
}

tod::CameraModel small_camera() { return {100, 100, 79.5, 59.5, 0.12, 160, 120}; }

TEST(Booth, PastTheTablesEdgeTheCameraSeesTheFloor) {
  Scene s = empty_scene();
  s.room.wall_x = 20, s.room.wall_back = 20, s.room.wall_front = -20;
  s.room.table = {-0.3, -0.2, 0.4, 0.25};
  s.room.floor_depth = 0.7;
  const double h = 1.0;  // the camera straight above the origin, looking down
  View v{small_camera(), look_at(V3(0, 0, h), V3(0, 0, 0), 0)};
  RenderOptions ro;
  ro.image = false;
  ro.depth = DepthKind::truth;
  const cv::Mat depth = render(s, v, ro).depth;
  const Eigen::Matrix3d r = v.world_to_camera.topLeftCorner<3, 3>();
  int table = 0, floor = 0;
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      // Independently: where the pixel's ray meets z = 0; the table if inside its rectangle.
      const V3 dc((x - v.camera.cx) / v.camera.fx, (y - v.camera.cy) / v.camera.fy, 1);
      const V3 d = r.transpose() * dc;
      const V3 p = V3(0, 0, h) + (h / -d.z()) * d;
      const bool on = p.x() >= -0.3 && p.x() <= 0.4 && p.y() >= -0.2 && p.y() <= 0.25;
      (on ? table : floor)++;
      ASSERT_NEAR(depth.at<float>(y, x), on ? h : h + 0.7, 1e-4) << "pixel " << x << ", " << y;
    }
  EXPECT_GT(table, 1000);
  EXPECT_GT(floor, 1000);
}

TEST(Booth, ALampGlowsOnItsWallByItsStrength) {
  Scene s = empty_scene();
  s.room.wall_back = 0.6;
  s.exposure = 0.5;  // the wall well below saturation, the glow added on top
  const V3 eye(0, -0.4, 0.5);
  View v{small_camera(), look_at(eye, V3(0, 0.6, 0.5), 0)};  // level, at the back wall
  RenderOptions ro;
  ro.lens_blur = 0;
  const cv::Mat off = render(s, v, ro).image;
  Lamp lamp;
  lamp.wall = Lamp::Wall::back;
  lamp.along = 0, lamp.height = 0.5, lamp.radius = 0.1, lamp.strength = 120;
  s.room.lamps = {lamp};
  const cv::Mat on = render(s, v, ro).image;
  // The lamp's centre is straight ahead (the image centre); 0.3 m beside it is 1 m from the
  // camera, so 30 px over at fx = 100: glow exp(-9) of the centre's.
  auto gain = [&](int x, int y) {
    const cv::Vec3b a = on.at<cv::Vec3b>(y, x), b = off.at<cv::Vec3b>(y, x);
    return (a[0] + a[1] + a[2] - b[0] - b[1] - b[2]) / 3.0;
  };
  EXPECT_NEAR(gain(79, 59), 0.5 * 120 * std::exp(-(0.005 * 0.005 * 2) / 0.01), 1.5);  // half a pixel off centre
  EXPECT_LT(std::abs(gain(109, 59)), 1.0);
  EXPECT_GT(gain(84, 59), gain(94, 59));  // falling off outwards
}

TEST(Booth, HazeBrightensTheGlassAndNothingElse) {
  Scene s = empty_scene();
  s.board_image.setTo(cv::Scalar(30, 30, 30));  // a dark mat under the glass
  s.object_to_world = Eigen::Matrix4d::Identity();
  s.object_to_world(2, 3) = -s.shape.box_min().z();  // standing on the board at the origin
  s.exposure = 0.5;                                  // no pixel saturates
  View v{small_camera(), look_at(V3(0, -0.35, 0.2), V3(0, 0, 0.04), 0)};
  RenderOptions ro;
  ro.lens_blur = 0;
  const RenderResult clean = render(s, v, ro);
  s.haze = 0.1;
  const RenderResult hazy = render(s, v, ro);
  int glass = 0;
  for (int y = 0; y < clean.image.rows; ++y)
    for (int x = 0; x < clean.image.cols; ++x) {
      const cv::Vec3b a = clean.image.at<cv::Vec3b>(y, x), b = hazy.image.at<cv::Vec3b>(y, x);
      const double gain = (b[0] + b[1] + b[2] - a[0] - a[1] - a[2]) / 3.0;
      if (clean.mask.at<uchar>(y, x)) {
        ++glass;
        // At least the front surface's scatter (0.5 x 0.1 x 216), at most that of the three
        // surfaces a ray crosses before it leaves (reflections share the same budget).
        EXPECT_GE(gain, 0.5 * 0.1 * 216 - 1.5) << "pixel " << x << ", " << y;
        EXPECT_LE(gain, 3 * 0.5 * 0.1 * 216 + 1.5) << "pixel " << x << ", " << y;
      } else {
        EXPECT_EQ(gain, 0) << "pixel " << x << ", " << y;
      }
      if (HasFailure()) return;
    }
  EXPECT_GT(glass, 200);
}

}  // namespace
}  // namespace kp::synth
