// label export-bop's refusals, each naming the file and the problem, and leaving nothing behind
// (the scene's contents are checked field by field by tests/cli/export_bop.sh).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <unistd.h>

#include "labeling/bop_export.h"
#include "tests/expect_error.h"

namespace kp::label {
namespace {

namespace fs = std::filesystem;
const fs::path kData(KEYPOSE_TEST_DATA);
const fs::path kSequence = kData / "tod_sample/bottle_0/texture_5_pose_0";

class BopExport : public ::testing::Test {
 protected:
  void SetUp() override {
    out_ = fs::temp_directory_path() / ("keypose_bop_" + std::to_string(::getpid()));
    fs::remove_all(out_);
  }
  void TearDown() override { fs::remove_all(out_); }
  BopExportOptions options() const { return {kSequence, kData / "tod_objects/bottle_0.obj", out_ / "bop"}; }
  fs::path out_;
};

TEST_F(BopExport, TheRealSampleExportsWithItsThreeFrames) {
  const BopExportReport r = export_bop(options());
  EXPECT_EQ(r.images, 3);
  EXPECT_EQ(r.depth_images, 0);
  EXPECT_TRUE(fs::exists(out_ / "bop/test/000001/rgb/000001.png"));
  EXPECT_TRUE(fs::exists(out_ / "bop/models/obj_000001.ply"));
  EXPECT_LT(r.worst_fit_rms_mm, 10.0);
}

TEST_F(BopExport, ACadFileWithAnotherKeypointCountIsRefusedAndNothingIsWritten) {
  BopExportOptions o = options();
  o.cad = kData / "tod_objects/ball_0.obj";  // one keypoint; the bottle's labels have two
  test::expect_error([&] { export_bop(o); }, {"000001_L.pbtxt", "2 keypoints", "ball_0.obj", "has 1"});
  EXPECT_FALSE(fs::exists(out_ / "bop"));
}

TEST_F(BopExport, DepthThatIsNotSixteenBitOrNotTheImageSizeIsRefused) {
  BopExportOptions o = options();
  o.depth_dir = out_ / "depth";
  fs::create_directories(o.depth_dir);
  cv::imwrite((o.depth_dir / "000002.png").string(), cv::Mat(720, 1280, CV_8UC1, cv::Scalar(9)));
  test::expect_error([&] { export_bop(o); }, {"000002.png", "16-bit"});
  cv::imwrite((o.depth_dir / "000002.png").string(), cv::Mat(10, 20, CV_16UC1, cv::Scalar(900)));
  test::expect_error([&] { export_bop(o); }, {"000002.png", "20x10", "1280x720"});
  EXPECT_FALSE(fs::exists(out_ / "bop"));
  cv::imwrite((o.depth_dir / "000002.png").string(), cv::Mat(720, 1280, CV_16UC1, cv::Scalar(900)));
  EXPECT_EQ(export_bop(o).depth_images, 1);
}

TEST_F(BopExport, AnExistingSceneNeedsOverwriteAndModelsOfOtherObjectsStay) {
  export_bop(options());
  test::expect_error([&] { export_bop(options()); }, {"000001 exists", "--scene-id", "--overwrite"});
  BopExportOptions o = options();
  o.scene_id = 2;
  o.obj_id = 7;
  export_bop(o);
  std::ifstream info(out_ / "bop/models/models_info.json");
  const std::string text((std::istreambuf_iterator<char>(info)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"1\""), std::string::npos);
  EXPECT_NE(text.find("\"7\""), std::string::npos);
  o.overwrite = true;
  EXPECT_EQ(export_bop(o).images, 3);
}

}  // namespace
}  // namespace kp::label
