// TOD I/O and geometry on the real sample (../shared/data, copied to tests/data): parsing, the
// seven views of a frame agreeing on the world points, the stereo relation, the model-camera
// resize against DESIGN.md's formulas, crops and targets; and bad input.
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "keypose/data/depth_io.h"
#include "keypose/data/image_io.h"
#include "keypose/data/sample.h"
#include "keypose/data/tod_io.h"
#include "tests/expect_error.h"

namespace kp::tod {
namespace {

using test::expect_error;

const fs::path kSample = fs::path(KEYPOSE_TEST_DATA) / "tod_sample/bottle_0/texture_5_pose_0";

TEST(TodSample, EveryFrameParses) {
  const Sequence s = read_sequence(kSample);
  EXPECT_EQ(s.object, "bottle_0");
  EXPECT_EQ(s.name, "texture_5_pose_0");
  EXPECT_EQ(s.params.num_kp, 2);
  EXPECT_EQ(s.params.resx, 1280);
  EXPECT_EQ(s.params.resy, 720);
  EXPECT_NEAR(s.params.camera.fx, 675.61713, 1e-4);
  ASSERT_EQ(s.frames.size(), 3u);
  for (const auto& f : s.frames) {
    EXPECT_EQ(f.left.proj_targets.size(), 6u) << f.id;
    EXPECT_EQ(f.left.kp_target.keypoints.size(), 2u);
    EXPECT_FALSE(f.mask.empty());
    EXPECT_FALSE(f.left.mirrored);
    const StereoImages im = load_images(s, f);
    EXPECT_EQ(im.left.cols, 1280);
    EXPECT_EQ(im.right.rows, 720);
  }
}

TEST(TodSample, WorldPointsOfAllSevenViewsAgree) {
  const Sequence s = read_sequence(kSample);
  for (const auto& f : s.frames) {
    std::vector<const View*> views{&f.left.kp_target};
    for (const auto& v : f.left.proj_targets) views.push_back(&v);
    ASSERT_EQ(views.size(), 7u);
    for (std::size_t k = 0; k < 2; ++k) {
      const Eigen::Vector3d ref = views[0]->world_point(k);
      for (const View* v : views) EXPECT_LT((v->world_point(k) - ref).norm(), 1e-5) << "frame " << f.id << " kp " << k;
    }
  }
}

TEST(TodSample, RightViewIsTheLeftShiftedByTheBaseline) {
  const Sequence s = read_sequence(kSample);
  for (const auto& f : s.frames) {
    const View& l = f.left.kp_target;
    const View& r = f.right.kp_target;
    const double fb = l.camera.fx * l.camera.baseline;
    for (std::size_t k = 0; k < 2; ++k) {
      EXPECT_NEAR(r.keypoints[k].u, l.keypoints[k].u - fb / l.keypoints[k].z, 2e-3) << f.id;
      EXPECT_NEAR(r.keypoints[k].v, l.keypoints[k].v, 2e-3);
      EXPECT_NEAR(r.keypoints[k].z, l.keypoints[k].z, 1e-6);
    }
    EXPECT_LT((right_from_left(l.world_to_camera, l.camera.baseline) - r.world_to_camera).norm(), 1e-5);
  }
}

TEST(TodSample, UvdAndXyzRoundTripThroughQAndP) {
  const Sequence s = read_sequence(kSample);
  const CameraModel& c = s.params.camera;
  const Eigen::Vector3d uvd(417.0, 412.0, 106.8);
  const Eigen::Vector3d xyz = c.uvd_to_xyz(uvd);
  EXPECT_NEAR(xyz.z(), c.fx * c.baseline / uvd.z(), 1e-9);
  EXPECT_NEAR(xyz.x(), (uvd.x() - c.cx) * c.baseline / uvd.z(), 1e-9);
  EXPECT_LT((c.xyz_to_uvd(xyz) - uvd).norm(), 1e-9);
  EXPECT_LT((c.Q() * c.P() - Eigen::Matrix4d::Identity() * (c.Q() * c.P())(0, 0)).norm(), 1e-9);
}

// DESIGN.md: scale = fx_orig / 400, leftover border over 1.5 px cropped evenly; u, v, cx, cy
// rescaled, z and baseline unchanged. Pixel centres at integers, as OpenCV's resize samples them.
TEST(ModelCamera, FirstFrameKeypointsLandWhereTheFormulasSay) {
  const Sequence s = read_sequence(kSample);
  const Frame& f = s.frames[0];
  const double fx = 675.61713, s_inv = fx / 400.0;               // DESIGN's scale: original px per model px
  const double scaled_w = 1280 / s_inv, scaled_h = 720 / s_inv;  // 757.8 x 426.3
  const int rw = static_cast<int>(std::lround(scaled_w)), rh = static_cast<int>(std::lround(scaled_h));
  const int crop_x = scaled_w - 756 > 1.5 ? (rw - 756) / 2 : 0, crop_y = scaled_h - 424 > 1.5 ? (rh - 424) / 2 : 0;
  EXPECT_EQ(crop_x, 1);
  EXPECT_EQ(crop_y, 1);
  const FrameLabels m = resize_labels(f.left, {});
  const View& v = m.kp_target;
  EXPECT_NEAR(v.camera.fx, 400.0, 1e-9);
  EXPECT_NEAR(v.camera.cx, (632.1181 + 0.5) / s_inv - 0.5 - crop_x, 1e-4);
  EXPECT_NEAR(v.camera.cy, (338.28537 + 0.5) / s_inv - 0.5 - crop_y, 1e-4);
  EXPECT_NEAR(v.camera.baseline, 0.120007, 1e-6);
  EXPECT_EQ(v.camera.resx, 756);
  EXPECT_EQ(v.camera.resy, 424);
  const double u0 = 417.01191, v0 = 412.04999, z0 = 0.75923024;
  EXPECT_NEAR(v.keypoints[0].u, (u0 + 0.5) / s_inv - 0.5 - crop_x, 1e-4);
  EXPECT_NEAR(v.keypoints[0].v, (v0 + 0.5) / s_inv - 0.5 - crop_y, 1e-4);
  EXPECT_NEAR(v.keypoints[0].z, z0, 1e-7);
  // Every proj_target resized too, and the world points survive the resize.
  ASSERT_EQ(m.proj_targets.size(), 6u);
  for (const auto& p : m.proj_targets) {
    EXPECT_NEAR(p.camera.fx, 400.0, 1e-9);
    EXPECT_LT((p.world_point(1) - f.left.kp_target.world_point(1)).norm(), 1e-5);
  }
  const cv::Mat img = resize_image(load_images(s, f).left, plan_resize(f.left.kp_target.camera, {}));
  EXPECT_EQ(img.cols, 756);
  EXPECT_EQ(img.rows, 424);
}

TEST(ModelCamera, ImageContentFollowsTheCoordinateMap) {
  // A dot drawn at a sub-pixel place in a 1280x720 image is found after the resize where
  // ResizePlan::u/v put it.
  CameraModel cam{675.61713, 675.61713, 632.1, 338.3, 0.12, 1280, 720};
  const ResizePlan plan = plan_resize(cam, {});
  for (const cv::Point2d p : {cv::Point2d(300.3, 200.7), cv::Point2d(1000.8, 555.2)}) {
    cv::Mat img(720, 1280, CV_8UC3, cv::Scalar::all(0));
    cv::circle(img, cv::Point(static_cast<int>(p.x * 256), static_cast<int>(p.y * 256)), 6 * 256, cv::Scalar::all(255),
               cv::FILLED, cv::LINE_AA, 8);
    const cv::Mat out = resize_image(img, plan);
    cv::Mat gray;
    cv::cvtColor(out, gray, cv::COLOR_BGR2GRAY);
    const cv::Moments m = cv::moments(gray);
    EXPECT_NEAR(m.m10 / m.m00, plan.u(p.x), 0.05);
    EXPECT_NEAR(m.m01 / m.m00, plan.v(p.y), 0.05);
  }
}

TEST(Crop, WindowRuleAndEdgeMargin) {
  const CropSpec spec;
  const CropWindow c = crop_window(400.4, 250.6, spec);
  EXPECT_EQ(c.left_x, 280);  // 400.4 - 120
  EXPECT_EQ(c.right_x, 250);
  EXPECT_EQ(c.top, 191);  // 250.6 - 60
  EXPECT_EQ(c.width, 180);
  EXPECT_EQ(c.height, 120);
  EXPECT_TRUE(crop_problem(c, 756, 424, 10).empty());
  EXPECT_FALSE(crop_problem(crop_window(70, 200, spec), 756, 424, 10).empty());   // right crop at x -80
  EXPECT_FALSE(crop_problem(crop_window(690, 200, spec), 756, 424, 10).empty());  // left crop past 746
  EXPECT_FALSE(crop_problem(crop_window(400, 65, spec), 756, 424, 10).empty());   // top at 5
  EXPECT_FALSE(crop_problem(crop_window(400, 360, spec), 756, 424, 10).empty());  // bottom at 420
  EXPECT_TRUE(crop_problem(crop_window(160, 70, spec), 756, 424, 10).empty());    // right crop at x 10: allowed
  const CropWindow b = crop_window_for_box(350, 200, 100, 60, spec);
  EXPECT_EQ(b.left_x, 400 - 120);
  EXPECT_EQ(b.top, 230 - 60);
  // Another shape: the reference's rule centroid - W/2 - (W - H)/2 does not depend on the offset.
  const CropWindow s = crop_window(200, 100, {96, 80, 42, 10});
  EXPECT_EQ(s.left_x, 200 - 48 - 8);
  EXPECT_EQ(s.right_x, 200 - 48 - 8 - 42);
  EXPECT_EQ(s.top, 100 - 40);
}

// A centre far off the image (a caller's 7.3e9, 1e300) is a crop off the image, never one wrapped
// back onto it by the conversion to pixels; a centre that is no number is refused by name.
TEST(Crop, FarCentresStayOffTheImage) {
  const CropSpec spec;
  for (const double far : {7.3e9, -7.3e9, 1e300, -1e300, 4.3e9})
    for (const auto& c : {crop_window(far, 200, spec), crop_window(400, far, spec)})
      EXPECT_FALSE(crop_problem(c, 756, 424, 0).empty()) << far << ": " << c.left_x << "," << c.top;
  kp::test::expect_error([&] { crop_window(std::nan(""), 200, spec); }, {"crop centre u is nan, not a finite number"});
}

// The range of centres whose windows fit, by hand for 180x120 crops 30 px apart in a 756x424
// image with a 10 px margin: u from 120 + 30 + 10 to 756 - 10 - 180 + 120, v from 70 to 354; its
// ends fit and a pixel beyond each does not.
TEST(Crop, CentreRangeIsWhereTheWindowsFit) {
  const CropSpec spec;
  const CentreRange r = crop_centre_range(spec, 756, 424, 10);
  EXPECT_DOUBLE_EQ(r.u_min, 160);
  EXPECT_DOUBLE_EQ(r.u_max, 686);
  EXPECT_DOUBLE_EQ(r.v_min, 70);
  EXPECT_DOUBLE_EQ(r.v_max, 354);
  for (double u : {r.u_min, r.u_max})
    for (double v : {r.v_min, r.v_max}) EXPECT_TRUE(crop_problem(crop_window(u, v, spec), 756, 424, 10).empty());
  EXPECT_FALSE(crop_problem(crop_window(r.u_min - 1, 200, spec), 756, 424, 10).empty());
  EXPECT_FALSE(crop_problem(crop_window(r.u_max + 1, 200, spec), 756, 424, 10).empty());
  EXPECT_FALSE(crop_problem(crop_window(400, r.v_min - 1, spec), 756, 424, 10).empty());
  EXPECT_FALSE(crop_problem(crop_window(400, r.v_max + 1, spec), 756, 424, 10).empty());
}

TEST(Targets, MapBackToTheFrameAndIntoTheOtherViews) {
  const Sequence s = read_sequence(kSample);
  const FrameLabels m = resize_labels(s.frames[1].left, {});
  const CropWindow c = crop_window(m.kp_target.keypoints[0].u, m.kp_target.keypoints[0].v, {});
  const SampleTargets t = make_targets(m.kp_target, m.proj_targets, c);
  ASSERT_EQ(t.uvd.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    const auto& kp = m.kp_target.keypoints[k];
    EXPECT_NEAR(t.uvd[k].x(), kp.u - c.left_x, 1e-9);
    EXPECT_NEAR(t.uvd[k].y(), kp.v - c.top, 1e-9);
    EXPECT_NEAR(t.uvd[k].z(), 400.0 * m.kp_target.camera.baseline / kp.z, 1e-9);
    // Crop UVD -> camera -> world -> each other view's UV: the labels there.
    const Eigen::Vector4d cam = t.crop_to_camera * t.uvd[k].homogeneous();
    const Eigen::Vector3d world = apply(t.to_world, cam.head<3>() / cam.w());
    EXPECT_LT((world - s.frames[1].left.kp_target.world_point(k)).norm(), 1e-5);
    for (int i = 0; i < kProjViews; ++i) {
      ASSERT_TRUE(t.proj_valid[i]);
      const Eigen::Vector4d p = t.proj[i] * world.homogeneous();
      EXPECT_NEAR(p.x() / p.w(), t.proj_uv[i][k].x(), 2e-3);
      EXPECT_NEAR(p.y() / p.w(), t.proj_uv[i][k].y(), 2e-3);
    }
  }
  // A frame with fewer views pads, marked as padding.
  const SampleTargets few = make_targets(m.kp_target, {m.proj_targets[0], m.proj_targets[1]}, c);
  EXPECT_TRUE(few.proj_valid[1]);
  EXPECT_FALSE(few.proj_valid[2]);
  EXPECT_EQ(few.proj_visible[4][0], 0.0f);
}

TEST(Targets, SymmetricPermutationsAreCyclic) {
  EXPECT_EQ(symmetric_permutations(2, {0}), (std::vector<std::vector<int>>{{0, 1}}));
  EXPECT_EQ(symmetric_permutations(3, {}), (std::vector<std::vector<int>>{{0, 1, 2}}));
  EXPECT_EQ(symmetric_permutations(3, {0, 1}), (std::vector<std::vector<int>>{{0, 1, 2}, {1, 0, 2}}));
  EXPECT_EQ(symmetric_permutations(4, {1, 2, 3}),
            (std::vector<std::vector<int>>{{0, 1, 2, 3}, {0, 2, 3, 1}, {0, 3, 1, 2}}));
  EXPECT_THROW(symmetric_permutations(2, {0, 2}), Error);
}

// Two predictions of a 4-keypoint object symmetric in 1-3: the second lists the rim points
// rotated by one; the order that matches them is the one that undoes the rotation.
TEST(Targets, TheClosestPermutationMatchesTheSameKeypoints) {
  const auto perms = symmetric_permutations(4, {1, 2, 3});
  const std::vector<Eigen::Vector3d> ref{{0, 0, 9}, {10, 0, 9}, {0, 10, 9}, {-10, 0, 9}};
  const std::vector<Eigen::Vector3d> rotated{{0.2, 0, 9}, {-9.8, 0.1, 9}, {10.1, 0, 9}, {0, 9.9, 9}};
  const std::vector<int>& p = closest_permutation(perms, rotated, ref);
  for (std::size_t j = 0; j < 4; ++j) EXPECT_LT((rotated[static_cast<std::size_t>(p[j])] - ref[j]).norm(), 0.3);
  EXPECT_EQ(closest_permutation(perms, ref, ref), perms.front());
  EXPECT_THROW(closest_permutation(perms, {ref.begin(), ref.begin() + 3}, ref), Error);
}

TEST(TodIo, WrittenLabelsReadBackAndMatchTheOriginal) {
  const fs::path dir = fs::temp_directory_path() / "keypose_tod_write";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const Sequence s = read_sequence(kSample);
  write_labels(dir / "x_L.pbtxt", s.frames[0].left);
  write_data_params(dir / "data_params.pbtxt", s.params);
  const FrameLabels back = read_labels(dir / "x_L.pbtxt");
  EXPECT_LT((back.kp_target.world_to_camera - s.frames[0].left.kp_target.world_to_camera).norm(), 1e-7);
  ASSERT_EQ(back.proj_targets.size(), 6u);
  EXPECT_NEAR(back.proj_targets[5].keypoints[1].u, s.frames[0].left.proj_targets[5].keypoints[1].u, 1e-4);
  EXPECT_EQ(read_data_params(dir / "data_params.pbtxt").num_kp, 2);
  // The text is the public format: field names as in the published files.
  std::ifstream in(dir / "x_L.pbtxt");
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  for (const char* field : {"kp_target {", "proj_targets {", "transform {", "element:", "keypoints {", "baseline:"})
    EXPECT_NE(text.find(field), std::string::npos) << field;
  EXPECT_FALSE(fs::exists(dir / "x_L.pbtxt.tmp"));
  fs::remove_all(dir);
}

// The dataset's depth images: float metres written and read back exactly, OpenEXR's other
// channels and the no-return values (NaN, infinity, negative) as the reader states.
TEST(TodIo, DepthImagesReadBackAsWrittenAndNoReturnsReadAsZero) {
  const fs::path dir = fs::temp_directory_path() / "keypose_tod_depth";
  fs::remove_all(dir);
  fs::create_directories(dir);
  cv::Mat z(36, 64, CV_32F);
  cv::randu(z, 0.3, 2.5);
  z.at<float>(0, 0) = 0;
  const fs::path p = depth_path(dir, "000004", DepthSource::sensor);
  EXPECT_EQ(p.filename(), "000004_Dt.exr");
  EXPECT_EQ(depth_path(dir, "000004", DepthSource::opaque).filename(), "000004_Do.exr");
  write_depth(p, z);
  EXPECT_EQ(cv::norm(read_depth(p, 64, 36), z, cv::NORM_INF), 0.0);
  cv::Mat odd = z.clone();
  odd.at<float>(1, 1) = std::nanf("");
  odd.at<float>(2, 2) = -1;
  odd.at<float>(3, 3) = INFINITY;
  cv::Mat three;
  cv::merge(std::vector<cv::Mat>{odd, cv::Mat(odd.size(), CV_32F, cv::Scalar(9)), odd}, three);
  write_image(dir / "three.exr", three);
  const cv::Mat back = read_depth(dir / "three.exr", 64, 36);
  EXPECT_EQ(back.at<float>(1, 1), 0.0f);
  EXPECT_EQ(back.at<float>(2, 2), 0.0f);
  EXPECT_EQ(back.at<float>(3, 3), 0.0f);
  EXPECT_EQ(back.at<float>(5, 5), z.at<float>(5, 5)) << "the first channel";
  EXPECT_EQ(parse_depth_source("opaque"), DepthSource::opaque);
  EXPECT_EQ(parse_depth_source("sensor"), DepthSource::sensor);
  EXPECT_FALSE(parse_depth_source("lidar"));
  fs::remove_all(dir);
}

TEST(TodIo, BadDepthImagesAreRefusedNamingTheFile) {
  const fs::path dir = fs::temp_directory_path() / "keypose_tod_bad_depth";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const cv::Mat z(36, 64, CV_32F, cv::Scalar(1.0));
  write_depth(dir / "a.exr", z);
  expect_error([&] { read_depth(dir / "a.exr", 640, 360); }, {"a.exr", "64x36", "640x360"});
  expect_error([&] { read_depth(dir / "missing.exr", 64, 36); }, {"missing.exr", "cannot read the depth image"});
  write_image(dir / "eight.png", cv::Mat(36, 64, CV_8U, cv::Scalar(3)));
  expect_error([&] { read_depth(dir / "eight.png", 64, 36); }, {"eight.png", "not floating point"});
  expect_error([&] { write_depth(dir / "b.exr", cv::Mat(36, 64, CV_16U)); }, {"b.exr", "float metres"});
  // Cut short, and a header that declares a huge image: refused before decoding.
  std::ifstream in(dir / "a.exr", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  std::ofstream(dir / "cut.exr", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  expect_error([&] { read_depth(dir / "cut.exr", 64, 36); }, {"cut.exr", "cannot read the depth image"});
  const std::size_t w = bytes.find("dataWindow");
  ASSERT_NE(w, std::string::npos);
  std::string huge = bytes;
  const std::size_t box = w + std::string("dataWindow").size() + 1 + std::string("box2i").size() + 1 + 4;
  for (int i = 8; i < 16; ++i) huge[box + i] = i % 4 == 3 ? '\x3f' : '\xff';  // xMax, yMax near 2^30
  std::ofstream(dir / "huge.exr", std::ios::binary) << huge;
  expect_error([&] { read_depth(dir / "huge.exr", 64, 36); }, {"huge.exr", "declares", "4096 px a side"});
  // OpenEXR keeps the last of a repeated attribute: a second dataWindow is refused, not trusted.
  const std::size_t attr = w, attr_end = box + 16;
  std::string twice = bytes;
  twice.insert(attr_end, huge.substr(attr, attr_end - attr));
  std::ofstream(dir / "twice.exr", std::ios::binary) << twice;
  expect_error([&] { read_depth(dir / "twice.exr", 64, 36); }, {"twice.exr", "dataWindow is repeated"});
  std::string tiled = bytes;
  tiled[5] = static_cast<char>(tiled[5] | 0x02);
  std::ofstream(dir / "tiled.exr", std::ios::binary) << tiled;
  expect_error([&] { read_depth(dir / "tiled.exr", 64, 36); }, {"tiled.exr", "only scanline images"});
  // An image read in colour (a left image) is never OpenEXR.
  expect_error([&] { read_image(dir / "a.exr", ImageMode::color, "the left image"); }, {"a.exr", "not a PNG or JPEG"});
  fs::remove_all(dir);
}

// ---- Bad input: each error names the file and the problem. ----

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("keypose_bad_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    seq_ = root_ / "bottle_0" / "texture_5_pose_0";
    fs::create_directories(seq_);
    for (const auto& e : fs::directory_iterator(kSample)) fs::copy(e.path(), seq_ / e.path().filename());
    for (const auto& e : fs::directory_iterator(seq_))
      fs::permissions(e.path(), fs::perms::owner_write, fs::perm_options::add);
  }
  void TearDown() override { fs::remove_all(root_); }

  void write(const fs::path& p, const std::string& text) {
    std::ofstream out(p, std::ios::trunc);
    out << text;
  }

  fs::path root_, seq_;
};

TEST_F(BadInput, MissingPng) {
  fs::remove(seq_ / "000002_R.png");
  expect_error([&] { read_sequence(seq_); }, {"000002_R.png", "missing"});
}

TEST_F(BadInput, TruncatedPbtxt) {
  std::ifstream in(seq_ / "000001_L.pbtxt");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  write(seq_ / "000001_L.pbtxt", text.substr(0, text.size() / 2));
  expect_error([&] { read_sequence(seq_); }, {"000001_L.pbtxt", "truncated"});
}

TEST_F(BadInput, MalformedPbtxt) {
  write(seq_ / "000003_R.pbtxt", "kp_target { transform { element: banana } }\n");
  expect_error([&] { read_sequence(seq_); }, {"000003_R.pbtxt:1:", "malformed"});
  write(seq_ / "000003_R.pbtxt", "");
  expect_error([&] { read_sequence(seq_); }, {"000003_R.pbtxt", "no kp_target"});
}

TEST_F(BadInput, KeypointCountDisagreesWithDataParams) {
  std::ifstream in(seq_ / "data_params.pbtxt");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  text.replace(text.find("num_kp: 2"), 9, "num_kp: 3");
  write(seq_ / "data_params.pbtxt", text);
  expect_error([&] { read_sequence(seq_); }, {"000001_L.pbtxt", "2 keypoints", "num_kp: 3"});
}

TEST_F(BadInput, ImagesOfMismatchedSize) {
  cv::Mat small(360, 640, CV_8UC3, cv::Scalar::all(9));
  cv::imwrite((seq_ / "000001_R.png").string(), small);
  const Sequence s = read_sequence(seq_);
  expect_error([&] { load_images(s, s.frames[0]); }, {"000001_R.png", "640x360", "1280x720"});
  cv::imwrite((seq_ / "000001_L.png").string(), small);
  cv::imwrite((seq_ / "000001_R.png").string(), small);
  expect_error([&] { load_images(s, s.frames[0]); }, {"000001_L.png", "640x360", "data_params"});
  write(seq_ / "000002_L.png", "not a png");
  expect_error([&] { load_images(s, s.frames[1]); }, {"000002_L.png", "cannot read"});
}

TEST_F(BadInput, EmptyFolder) {
  const fs::path empty = root_ / "empty";
  fs::create_directories(empty);
  expect_error([&] { read_dataset({empty}); }, {"empty", "no TOD sequences"});
  fs::remove(seq_ / "data_params.pbtxt");
  expect_error([&] { read_sequence(seq_); }, {"data_params.pbtxt", "missing"});
}

TEST_F(BadInput, TreeLoadsTheGoodSequencesAndReportsTheRest) {
  const fs::path bad = root_ / "bottle_0" / "texture_6_pose_0";
  fs::create_directories(bad);
  fs::copy(seq_ / "data_params.pbtxt", bad / "data_params.pbtxt");
  fs::copy(seq_ / "000001_L.pbtxt", bad / "000001_L.pbtxt");  // no images, no right labels
  const Dataset d = read_dataset({root_});
  ASSERT_EQ(d.sequences.size(), 1u);
  EXPECT_EQ(d.sequences[0].name, "texture_5_pose_0");
  ASSERT_EQ(d.problems.size(), 1u);
  EXPECT_NE(d.problems[0].find("texture_6_pose_0"), std::string::npos) << d.problems[0];
  EXPECT_NE(d.problems[0].find("missing"), std::string::npos) << d.problems[0];
}

// A frame's object-free twin (object_free/<id>_{L,R}.png): loaded into the model frame when there,
// none when not; a lone left image or a twin of another size is refused, naming the file.
TEST_F(BadInput, ObjectFreeTwinsLoadBesideTheirFrame) {
  const Sequence s = read_sequence(seq_);
  const Frame& frame = s.frames[0];
  EXPECT_FALSE(load_object_free_images(s, frame));
  EXPECT_TRUE(load_model_frame(s, frame, {}).free_left.empty());
  const fs::path dir = seq_ / kObjectFreeFolder;
  fs::create_directories(dir);
  const cv::Mat like = load_images(s, frame).left;
  const fs::path left = dir / (frame.id + "_L.png"), right = dir / (frame.id + "_R.png");
  cv::imwrite(left.string(), cv::Mat(like.size(), CV_8UC3, cv::Scalar(10, 20, 30)));
  expect_error([&] { load_object_free_images(s, frame); }, {right.string(), "missing"});
  cv::imwrite(right.string(), cv::Mat(like.size(), CV_8UC3, cv::Scalar(200, 210, 220)));
  const ModelFrame f = load_model_frame(s, frame, {});
  ASSERT_EQ(f.free_left.size(), f.left.size());
  ASSERT_EQ(f.free_right.size(), f.right.size());
  EXPECT_NEAR(cv::mean(f.free_left)[2], 30, 0.5);
  EXPECT_NEAR(cv::mean(f.free_right)[2], 220, 0.5);
  EXPECT_EQ(f.bytes(), 4 * f.left.total() * f.left.elemSize());
  EXPECT_TRUE(load_model_frame(s, s.frames[1], {}).free_left.empty()) << "only the first frame has a twin";
  cv::imwrite(right.string(), cv::Mat(10, 12, CV_8UC3, cv::Scalar::all(0)));
  expect_error([&] { load_object_free_images(s, frame); }, {right.string(), "12x10", "differs"});
}

}  // namespace
}  // namespace kp::tod
