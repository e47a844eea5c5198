// Synthetic scans: the TOD reader loads them, libapriltag finds the board in every frame that
// sees 3 or more tags (at the corners the board file says), the keypoints fall on the object's
// pixels, a seed always gives the same scan, and bad options give clear errors. Also writes a
// side-by-side of a synthetic and the real sample frame into the build folder.
#include <apriltag/apriltag.h>
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <unistd.h>

#include "core/error.h"
#include "keypose/data/tod_io.h"
#include "synth/renderer.h"
#include "synth/scan.h"
#include "synth/texture.h"
#include "tags/tag_family.h"
#include "tests/child_process.h"
#include "tests/expect_error.h"

namespace kp::synth {
namespace {

namespace fs = std::filesystem;

using test::expect_error;

// One scan shared by the tests: 8 frames of a glass mug on pebbles.
class Scan : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // CTest runs each case of this suite as its own process, in parallel: one folder per process.
    dir_ = fs::temp_directory_path() / ("keypose_synth_scan_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    ScanOptions o;
    o.out = dir_;
    o.object = "mug";
    o.texture = "pebbles";
    o.trajectory.frames = 8;
    o.seed = 3;
    o.opaque_twin = true;
    result_ = new ScanResult(make_scan(o));
  }
  static void TearDownTestSuite() {
    delete result_;
    fs::remove_all(dir_);
  }
  static fs::path dir_;
  static ScanResult* result_;
};
fs::path Scan::dir_;
ScanResult* Scan::result_ = nullptr;

TEST_F(Scan, TheTodReaderLoadsIt) {
  const tod::Sequence s = tod::read_sequence(dir_);
  ASSERT_EQ(s.frames.size(), 8u);
  EXPECT_EQ(s.params.num_kp, 3);
  EXPECT_NEAR(s.params.camera.fx, 675.61713, 1e-3);
  for (const auto& f : s.frames) {
    EXPECT_EQ(f.left.proj_targets.size(), 6u);
    EXPECT_FALSE(f.mask.empty());
    EXPECT_FALSE(f.border.empty());
    // The seven views agree on the world points, as in the real data.
    for (std::size_t k = 0; k < 3; ++k)
      for (const auto& v : f.left.proj_targets)
        EXPECT_LT((v.world_point(k) - f.left.kp_target.world_point(k)).norm(), 2e-5);
    const tod::StereoImages im = tod::load_images(s, f);
    EXPECT_EQ(im.left.cols, 1280);
  }
  for (const char* p : {"board.yaml", "clicks.json", "truth.json", "object.obj", "depth/camera.json",
                        "depth/000001_true.png", "depth/000001_tof.png", "opaque/000001_L.png"})
    EXPECT_TRUE(fs::exists(dir_ / p)) << p;
  EXPECT_FALSE(fs::exists(dir_.string() + ".partial"));
}

TEST_F(Scan, AprilTagFindsTheBoardWhereverThreeTagsAreInView) {
  const Board board = read_board(dir_ / "board.yaml");
  const TagFamily family(board.family);
  apriltag_detector_t* det = apriltag_detector_create();
  apriltag_detector_add_family(det, family.get());
  det->quad_decimate = 1;
  det->refine_edges = true;
  const tod::Sequence s = tod::read_sequence(dir_);
  int frames_with_board = 0;
  std::vector<double> errors;
  Eigen::Vector2d bias = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < s.frames.size(); ++i) {
    cv::Mat gray;
    cv::cvtColor(tod::load_images(s, s.frames[i]).left, gray, cv::COLOR_BGR2GRAY);
    image_u8_t im{gray.cols, gray.rows, static_cast<int32_t>(gray.step), gray.data};
    zarray_t* found = apriltag_detector_detect(det, &im);
    const tod::View& v = s.frames[i].left.kp_target;
    int matched = 0;
    for (int d = 0; d < zarray_size(found); ++d) {
      apriltag_detection_t* t;
      zarray_get(found, d, &t);
      const BoardTag* tag = board.find(t->id);
      ASSERT_NE(tag, nullptr) << "a detection with an id not on the board: " << t->id;
      const auto corners = board.corners(static_cast<std::size_t>(tag - board.tags.data()));
      for (int c = 0; c < 4; ++c) {
        const Eigen::Vector3d uvd =
            v.camera.xyz_to_uvd(tod::apply(v.world_to_camera, corners[static_cast<std::size_t>(c)]));
        // libapriltag's corners sit 0.5 px from OpenCV's pixel-centre convention.
        const Eigen::Vector2d e(t->p[c][0] - 0.5 - uvd.x(), t->p[c][1] - 0.5 - uvd.y());
        errors.push_back(e.norm());
        bias += e;
        EXPECT_LT(e.norm(), 3.0) << "frame " << i << " tag " << t->id << " corner " << c;
      }
      ++matched;
    }
    apriltag_detections_destroy(found);
    if (result_->tags_seen[i] >= 3) {
      EXPECT_GE(matched, 3) << "frame " << i << " sees " << result_->tags_seen[i] << " tags, detected " << matched;
      ++frames_with_board;
    }
  }
  apriltag_detector_destroy(det);
  EXPECT_GE(frames_with_board, 6);
  // Corners sit where the board file puts them: unbiased, nearly all within a pixel (a corner
  // seen through the glass object is displaced by its refraction).
  ASSERT_FALSE(errors.empty());
  bias /= static_cast<double>(errors.size());
  EXPECT_LT(bias.norm(), 0.1) << "mean corner offset " << bias.transpose();
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() * 95 / 100], 1.0);
}

TEST_F(Scan, KeypointsFallOnTheObject) {
  const tod::Sequence s = tod::read_sequence(dir_);
  for (const auto& f : s.frames) {
    const cv::Mat mask = cv::imread(f.mask.string(), cv::IMREAD_GRAYSCALE);
    cv::Mat near;
    cv::dilate(mask, near, cv::Mat(), {-1, -1}, 2);  // keypoints on the silhouette's edge count
    for (const auto& k : f.left.kp_target.keypoints) {
      const int u = static_cast<int>(std::lround(k.u)), v = static_cast<int>(std::lround(k.v));
      ASSERT_TRUE(u >= 0 && v >= 0 && u < mask.cols && v < mask.rows);
      EXPECT_GT(near.at<uchar>(v, u), 0) << f.id << " keypoint at " << k.u << ", " << k.v;
    }
  }
}

TEST_F(Scan, ClicksTruthAndDepthAreConsistent) {
  std::ifstream in(dir_ / "clicks.json");
  const auto clicks = nlohmann::json::parse(in);
  EXPECT_EQ(clicks["keypoints"], 3);
  EXPECT_EQ(clicks["views"].size(), 6u);
  const tod::Sequence s = tod::read_sequence(dir_);
  for (const auto& view : clicks["views"]) {
    const std::string id = view["frame"];
    const auto it = std::find_if(s.frames.begin(), s.frames.end(), [&](const auto& f) { return f.id == id; });
    ASSERT_NE(it, s.frames.end());
    for (int k = 0; k < 3; ++k) {  // clicks are the projections plus a few pixels of noise
      EXPECT_NEAR(view["points"][k][0].get<double>(), it->left.kp_target.keypoints[static_cast<std::size_t>(k)].u, 10);
      EXPECT_NEAR(view["points"][k][1].get<double>(), it->left.kp_target.keypoints[static_cast<std::size_t>(k)].v, 10);
    }
  }
  const cv::Mat truth = cv::imread((dir_ / "depth/000002_true.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat tof = cv::imread((dir_ / "depth/000002_tof.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(truth.type(), CV_16UC1);
  double lo, hi;
  cv::minMaxLoc(truth, &lo, &hi);
  EXPECT_GT(hi, 300);  // millimetres to the board
  EXPECT_LT(hi, 4000);
  EXPECT_GT(cv::norm(truth, tof, cv::NORM_L1), 0.0) << "the glass must change the time-of-flight depth";
}

// A quick scan: `frames` frames at 640x360, no depth, 2 clicked views.
ScanOptions small_scan(int frames) {
  ScanOptions o;
  o.trajectory.frames = frames;
  o.camera = tod::CameraModel{337.8, 337.8, 319.5, 179.5, 0.12, 640, 360};
  o.depth = false;
  o.click_views = 2;
  return o;
}

TEST(Synth, ASeedAlwaysGivesTheSameScan) {
  ScanOptions o = small_scan(2);
  std::vector<cv::Mat> images;
  for (int run = 0; run < 2; ++run) {
    o.out = fs::temp_directory_path() / ("keypose_synth_seed" + std::to_string(run));
    fs::remove_all(o.out);
    make_scan(o);
    images.push_back(cv::imread((o.out / "000002_R.png").string()));
    fs::remove_all(o.out);
  }
  EXPECT_EQ(cv::norm(images[0], images[1], cv::NORM_INF), 0.0);
}

// The bytes of every file under dir, by relative path.
std::map<std::string, std::string> folder_bytes(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) {
      std::ifstream in(e.path(), std::ios::binary);
      std::stringstream text;
      text << in.rdbuf();
      files[fs::relative(e.path(), dir).string()] = text.str();
    }
  return files;
}

// A scan killed mid-way (a child process that _exits from the progress callback, nothing cleaned
// up) continues where it stopped: the second run renders only the frames the first did not
// finish, and the result is the unbroken scan, byte for byte.
TEST(Synth, AKilledScanContinuesWhereItStopped) {
  ScanOptions o = small_scan(6);
  o.threads = 2;
  o.out = fs::temp_directory_path() / "keypose_synth_unbroken";
  fs::remove_all(o.out);
  make_scan(o);
  const auto unbroken = folder_bytes(o.out);
  fs::remove_all(o.out);

  o.out = fs::temp_directory_path() / "keypose_synth_killed";
  fs::remove_all(o.out);
  fs::remove_all(o.out.string() + ".partial");
  const int status = test::exit_status_of_child([&] {
    ScanOptions killed = o;
    killed.threads = 1;
    killed.progress = [](int done, int) {
      if (done >= 3) ::_exit(3);
    };
    make_scan(killed);
    return 4;
  });
  ASSERT_EQ(status, 3);
  ASSERT_FALSE(fs::exists(o.out));
  ASSERT_TRUE(fs::exists(o.out.string() + ".partial"));
  int first_report = -1;
  o.progress = [&](int done, int) {
    if (first_report < 0) first_report = done;
  };
  make_scan(o);
  EXPECT_EQ(first_report, 3) << "the continued scan starts at the 3 frames the killed one finished";
  EXPECT_FALSE(fs::exists(o.out.string() + ".partial"));
  EXPECT_TRUE(folder_bytes(o.out) == unbroken) << "the continued scan differs from the unbroken one";
  fs::remove_all(o.out);
}

// Object-free frames are the views they name with the object taken away: its pixels change (the
// board shows where the glass was), the rest of the frame is the same pixels (the same noise) but
// for the object's faint shadow; a finished scan gains them when asked, once.
TEST(Synth, ObjectFreeFramesAreTheSameViewsWithoutTheObject) {
  ScanOptions o = small_scan(4);
  o.out = fs::temp_directory_path() / "keypose_synth_object_free";
  fs::remove_all(o.out);
  make_scan(o);
  EXPECT_FALSE(fs::exists(o.out / kObjectFreeFolder)) << "none asked for";
  o.object_free_frames = 2;
  EXPECT_EQ(add_object_free_frames(o), 2);
  EXPECT_EQ(add_object_free_frames(o), 0) << "rendered once";
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(o.out / kObjectFreeFolder)) files.push_back(e.path().filename());
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<std::string>{"000001_L.png", "000001_R.png", "000003_L.png", "000003_R.png"}));
  EXPECT_FALSE(fs::exists(o.out / (std::string(kObjectFreeFolder) + ".partial")));
  for (const char* id : {"000001", "000003"}) {
    const cv::Mat with = cv::imread((o.out / (std::string(id) + "_L.png")).string());
    const cv::Mat without = cv::imread((o.out / kObjectFreeFolder / (std::string(id) + "_L.png")).string());
    const cv::Mat mask = cv::imread((o.out / (std::string(id) + "_mask.png")).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(without.empty());
    ASSERT_GT(cv::countNonZero(mask), 200) << id << ": the object is in view";
    cv::Mat diff, grey, near;
    cv::absdiff(with, without, diff);
    cv::cvtColor(diff, grey, cv::COLOR_BGR2GRAY);
    cv::dilate(mask, near, cv::getStructuringElement(cv::MORPH_ELLIPSE, {61, 61}));
    EXPECT_GT(cv::mean(grey, mask)[0], 6.0) << id << ": the object's pixels change";
    EXPECT_LT(cv::mean(grey, ~near)[0], 0.5) << id << ": away from the object the frame is the same";
    EXPECT_LT(cv::countNonZero(grey > 3), cv::countNonZero(near)) << id << ": what changes lies about the object";
  }
  fs::remove_all(o.out);
}

// The symmetric object: the loving cup is its own mirror image across the xz plane (so a half
// turn about its axis maps it onto itself), its two handle keypoints swap under that mirror and
// lie on the handles' outer surface, like the mug's one; its box holds both handles.
TEST(Synth, TheLovingCupIsSymmetricAndItsHandleKeypointsSwap) {
  const Shape cup(object_kind("loving_cup"), {});
  const Shape mug(object_kind("mug"), cup.params());
  const auto k = cup.keypoints();
  ASSERT_EQ(k.size(), 4u);
  EXPECT_LT((k[3] - Eigen::Vector3d(k[2].x(), -k[2].y(), k[2].z())).norm(), 1e-12);
  EXPECT_LT((k[2] - mug.keypoints()[2]).norm(), 1e-12) << "the mug's handle";
  for (const auto& h : {k[2], k[3]}) {
    const Eigen::Vector3d out = h * (1 + 0.06 / h.norm());  // beyond the keypoint, away from the axis
    EXPECT_LT(cup.sdf(h), 0.0) << "the keypoint is inside the handle's tube";
    EXPECT_GT(cup.sdf(out), 0.0);
    EXPECT_LT(h.y(), cup.box_max().y());
    EXPECT_GT(h.y(), cup.box_min().y());
  }
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.08, 0.08);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d q(u(rng), u(rng), u(rng));
    EXPECT_NEAR(cup.sdf(q), cup.sdf(Eigen::Vector3d(q.x(), -q.y(), q.z())), 1e-12);
    EXPECT_NEAR(cup.sdf(q), cup.sdf(Eigen::Vector3d(-q.x(), -q.y(), q.z())), 1e-12) << "a half turn";
    if (q.y() > 0.001) EXPECT_NEAR(cup.sdf(q), mug.sdf(q), 1e-12) << "the +y half is the mug's";
  }
  EXPECT_GT(mug.sdf(Eigen::Vector3d(k[3])), 0.0) << "the mug has no -y handle";
}

TEST(Synth, BadOptionsGiveClearErrors) {
  ScanOptions o;
  o.out = fs::temp_directory_path() / "keypose_synth_bad";
  fs::remove_all(o.out);
  o.trajectory.frames = 2;
  o.object = "vase";
  expect_error([&] { make_scan(o); }, {"unknown object 'vase'", "bottle", "mug or loving_cup"});
  o.object = "bottle";
  o.texture = "marble";
  expect_error([&] { make_scan(o); }, {"unknown texture 'marble'", "pebbles"});
  o.texture = "wood";
  Board b = default_board();
  b.tags[1].center = b.tags[0].center + Eigen::Vector2d(0.03, 0);
  o.board = b;
  expect_error([&] { make_scan(o); }, {"tags 0 and 1 overlap"});
  o.board = default_board();
  o.trajectory.min_distance = 6;
  o.trajectory.max_distance = 8;
  expect_error([&] { make_scan(o); }, {"never sees 3 tags"});
  EXPECT_FALSE(fs::exists(o.out));
  EXPECT_FALSE(fs::exists(o.out.string() + ".partial"));
  expect_error([&] { parse_board("family: tag36h11\ntags:\n  - {id: 0, center: [0, 0]}\n", "b.yaml"); },
               {"b.yaml", "at least 3"});
  expect_error([&] { parse_board("family: tag99h1\ntags: []\n", "b.yaml"); }, {"unknown AprilTag family 'tag99h1'"});
}

TEST(Synth, PictureBesideTheRealSample) {
  ScanOptions o;
  o.out = fs::path(KEYPOSE_BINARY_DIR) / "synthetic_scan";
  o.overwrite = true;
  o.trajectory.frames = 3;
  o.trajectory.min_elevation = o.trajectory.max_elevation = 35;
  o.trajectory.min_distance = o.trajectory.max_distance = 0.7;
  o.texture = "fabric";
  o.depth = false;
  make_scan(o);
  cv::Mat synthetic = cv::imread((o.out / "000002_L.png").string());
  cv::Mat real =
      cv::imread((fs::path(KEYPOSE_TEST_DATA) / "tod_sample/bottle_0/texture_5_pose_0/000001_L.png").string());
  cv::Mat side;
  cv::hconcat(synthetic, real, side);
  cv::putText(side, "synthetic (keypose synth)", {20, 40}, cv::FONT_HERSHEY_SIMPLEX, 1.2, {0, 0, 0}, 3);
  cv::putText(side, "real (TOD sample)", {1300, 40}, cv::FONT_HERSHEY_SIMPLEX, 1.2, {0, 0, 0}, 3);
  const fs::path out = fs::path(KEYPOSE_BINARY_DIR) / "synthetic_vs_real.png";
  tod::write_image(out, side);
  std::printf("wrote %s\n", out.string().c_str());
  EXPECT_TRUE(fs::exists(out));
}

}  // namespace
}  // namespace kp::synth
