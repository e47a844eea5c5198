// Training corpora: the dataset's layout, instances that differ, a split file whose held-out data
// no training scan shows (checked against what each rendered scan's truth.json says it shows,
// not against the split's own lists), and a killed run that continues to the same corpus.
#include <gtest/gtest.h>

#include <chrono>

#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <unistd.h>

#include "keypose/data/split.h"
#include "keypose/data/tod_io.h"
#include "synth/corpus.h"
#include "synth/texture.h"
#include "tests/expect_error.h"

namespace kp::synth {
namespace {

namespace fs = std::filesystem;

CorpusOptions tiny(const fs::path& out) {
  CorpusOptions o;
  o.out = out;
  o.objects = {"bottle", "mug"};
  o.instances = 2;
  o.heldout_instances = 1;
  o.textures = 4;
  o.test_textures = 1;
  o.val_textures = 1;
  o.poses = 2;
  o.frames = 2;
  o.seed = 5;
  o.camera = tod_camera();
  o.camera.fx = o.camera.fy = o.camera.fx * 480 / 1280;
  o.camera.resx = 480;
  o.camera.resy = 270;
  o.camera.cx = 239.5;
  o.camera.cy = 134.5;
  return o;
}

std::string file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

nlohmann::json truth_of(const fs::path& scan) {
  std::ifstream in(scan / "truth.json");
  return nlohmann::json::parse(in);
}

class Corpus : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("keypose_corpus_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    result_ = new CorpusResult(make_corpus(tiny(dir_)));
  }
  static void TearDownTestSuite() {
    delete result_;
    fs::remove_all(dir_);
  }
  static fs::path dir_;
  static CorpusResult* result_;
};
fs::path Corpus::dir_;
CorpusResult* Corpus::result_ = nullptr;

TEST_F(Corpus, FollowsTheDatasetLayout) {
  EXPECT_EQ(result_->scans, 2 * 2 * 4 * 2);
  EXPECT_EQ(result_->rendered, result_->scans);
  for (const std::string object : {"bottle", "mug"})
    for (int i = 0; i < 2; ++i) {
      const std::string instance = object + "_" + std::to_string(i);
      EXPECT_TRUE(fs::is_regular_file(dir_ / "objects" / (instance + ".obj"))) << instance;
      for (int j = 0; j < 4; ++j)
        for (int k = 0; k < 2; ++k) {
          const fs::path scan = dir_ / instance / ("texture_" + std::to_string(j) + "_pose_" + std::to_string(k));
          const tod::Sequence s = tod::read_sequence(scan);
          EXPECT_EQ(s.frames.size(), 2u) << scan;
          EXPECT_EQ(s.params.num_kp, object == std::string("mug") ? 3 : 2);
        }
    }
  for (int j = 0; j < 4; ++j)
    EXPECT_TRUE(fs::is_regular_file(dir_ / "textures" / ("texture_" + std::to_string(j) + ".png")));
}

TEST_F(Corpus, InstancesPosesAndTexturesDiffer) {
  // Two poses of one texture: the same board texture, the object elsewhere.
  const auto a = truth_of(dir_ / "bottle_0" / "texture_1_pose_0"), b = truth_of(dir_ / "bottle_0" / "texture_1_pose_1");
  EXPECT_EQ(a["texture_seed"], b["texture_seed"]);
  EXPECT_NE(a["object_to_world"], b["object_to_world"]);
  EXPECT_EQ(a["object_params"], b["object_params"]);
  const auto c = truth_of(dir_ / "bottle_1" / "texture_1_pose_0"), d = truth_of(dir_ / "bottle_0" / "texture_2_pose_0");
  EXPECT_NE(a["object_params"], c["object_params"]) << "instances must differ in shape";
  EXPECT_NE(a["texture_seed"], d["texture_seed"]);
}

TEST_F(Corpus, HeldOutDataNeverAppearsInTraining) {
  const tod::Split split = tod::read_split(dir_ / "split.json");
  for (const char* set : {"train", "val", "test_texture", "test_instance"})
    ASSERT_FALSE(split.sets.count(set) == 0 || split.sets.at(set).empty()) << set;
  // What the training scans show, from their own truth files.
  std::set<std::uint64_t> train_textures;
  std::set<std::string> train_shapes, train_instances;
  for (const auto& rel : split.sets.at("train")) {
    const auto t = truth_of(dir_ / rel);
    train_textures.insert(t["texture_seed"].get<std::uint64_t>());
    train_shapes.insert(t["object"].get<std::string>() + t["object_params"].dump());
    train_instances.insert(fs::path(rel).parent_path().string());
  }
  std::set<std::string> listed;
  for (const auto& [name, list] : split.sets)
    for (const auto& rel : list) {
      EXPECT_TRUE(listed.insert(rel).second) << rel << " is in two sets";
      if (name == "train") continue;
      const auto t = truth_of(dir_ / rel);
      if (name == "val" || name == "test_texture") {
        EXPECT_EQ(train_textures.count(t["texture_seed"].get<std::uint64_t>()), 0u) << rel << ": its texture trains";
        EXPECT_EQ(train_shapes.count(t["object"].get<std::string>() + t["object_params"].dump()), 1u)
            << rel << ": instance-level tests use the training instances";
      }
      if (name == "test_instance") {
        EXPECT_EQ(train_shapes.count(t["object"].get<std::string>() + t["object_params"].dump()), 0u)
            << rel << ": its object trains";
        EXPECT_EQ(train_instances.count(fs::path(rel).parent_path().string()), 0u) << rel;
      }
    }
  // The validation and test textures are distinct too.
  std::set<std::uint64_t> val;
  for (const auto& rel : split.sets.at("val")) val.insert(truth_of(dir_ / rel)["texture_seed"].get<std::uint64_t>());
  for (const auto& rel : split.sets.at("test_texture"))
    EXPECT_EQ(val.count(truth_of(dir_ / rel)["texture_seed"].get<std::uint64_t>()), 0u) << rel;
}

// The same on pixels: the board texture each held-out scan shows (textures/texture_<j>.png, as
// printed) differs from every training scan's, so a held-out texture that is a training one
// under another seed or name fails. Mutation: texture j of the test set written as a copy of a
// training texture fails here and passed the seed checks above.
TEST_F(Corpus, HeldOutTexturesDifferFromEveryTrainingTextureOnPixels) {
  const tod::Split split = tod::read_split(dir_ / "split.json");
  auto texture_of = [&](const std::string& rel) {
    const std::string seq = fs::path(rel).filename().string();  // texture_<j>_pose_<k>
    const fs::path png = dir_ / "textures" / (seq.substr(0, seq.find("_pose_")) + ".png");
    cv::Mat m = cv::imread(png.string(), cv::IMREAD_COLOR);
    EXPECT_FALSE(m.empty()) << png << " is missing or unreadable";
    return std::pair{png, m};
  };
  std::map<fs::path, cv::Mat> train;
  for (const auto& rel : split.sets.at("train")) train.insert(texture_of(rel));
  ASSERT_GE(train.size(), 2u);
  for (const char* set : {"val", "test_texture"})
    for (const auto& rel : split.sets.at(set)) {
      const auto [png, held] = texture_of(rel);
      ASSERT_FALSE(held.empty());
      EXPECT_EQ(train.count(png), 0u) << rel << " shows a training texture file";
      for (const auto& [other, pixels] : train) {
        ASSERT_EQ(pixels.size(), held.size()) << other;
        const double mean_abs = cv::norm(held, pixels, cv::NORM_L1) / static_cast<double>(held.total() * 3);
        EXPECT_GT(mean_abs, 4.0) << rel << ": its texture " << png << " is (nearly) the training texture " << other;
      }
    }
}

// --faded-mats: the share of procedural mats drawn faded; 0 is every mat at full contrast, as
// corpora were before the option (their corpus.json does not name it), 1 every one faded. Each
// mat is printed (textures/texture_<j>.png) in the tone its scan is rendered in (truth.json): the
// file's statistics against the untoned pattern's under that tone. Mutations: the scans rendered
// without the tone (s.look.mat left as default), or the file printed without it, fail here.
TEST(CorpusRun, FadedMatsFollowTheirShareOneTonePerMat) {
  for (const double share : {0.0, 1.0}) {
    const fs::path dir = fs::temp_directory_path() / ("keypose_corpus_mats_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    CorpusOptions o = tiny(dir);
    o.objects = {"bottle"};
    o.instances = 1;
    o.heldout_instances = 0;
    o.textures = 6;
    o.poses = 1;
    o.faded_mats = share;
    make_corpus(o);
    std::ifstream in(dir / "corpus.json");
    EXPECT_EQ(nlohmann::json::parse(in).contains("faded_mats"), share > 0) << share;
    for (int j = 0; j < 6; ++j) {
      const std::string tex = "texture_" + std::to_string(j);
      const auto t = truth_of(dir / "bottle_0" / (tex + "_pose_0"));
      const double c = t["mat_tone"]["contrast"].get<double>();
      if (share == 0)
        EXPECT_EQ(c, 1.0) << tex;
      else
        EXPECT_TRUE(c >= 0.1 && c <= 0.6) << tex << ": contrast " << c;
      const cv::Mat printed = cv::imread((dir / "textures" / (tex + ".png")).string(), cv::IMREAD_COLOR);
      ASSERT_FALSE(printed.empty()) << tex;
      const cv::Mat plain = make_texture(t["texture"].get<std::string>(), printed.cols, printed.rows,
                                         t["texture_seed"].get<std::uint64_t>());
      cv::Scalar m0, s0, m, s;
      cv::meanStdDev(plain, m0, s0);
      cv::meanStdDev(printed, m, s);
      for (int ch = 0; ch < 3; ++ch) {
        EXPECT_NEAR(m[ch], c * m0[ch] + (1 - c) * t["mat_tone"]["level"][ch].get<double>(), 0.51) << tex;
        EXPECT_NEAR(s[ch], c * s0[ch], 0.5 + 0.02 * s0[ch]) << tex;
      }
    }
    fs::remove_all(dir);
  }
}

TEST(CorpusRun, AKilledRunContinuesToTheSameCorpus) {
  const fs::path dir = fs::temp_directory_path() / ("keypose_corpus_resume_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  CorpusOptions o = tiny(dir);
  o.objects = {"bottle"};
  o.textures = 3;
  o.poses = 1;
  const CorpusResult first = make_corpus(o);
  ASSERT_EQ(first.scans, 6);
  const fs::path scan = dir / "bottle_1" / "texture_2_pose_0";
  const std::string png = file_bytes(scan / "000002_L.png");
  // As a kill leaves it: one scan gone, one half-written folder beside it.
  fs::remove_all(scan);
  fs::create_directories(scan.string() + ".partial");
  const CorpusResult second = make_corpus(o);
  EXPECT_EQ(second.rendered, 1);
  EXPECT_EQ(second.reused, 5);
  EXPECT_EQ(file_bytes(scan / "000002_L.png"), png) << "the continued run must render the same scan";
  EXPECT_FALSE(fs::exists(scan.string() + ".partial"));

  CorpusOptions other = o;
  other.frames = 3;
  test::expect_error([&] { make_corpus(other); }, {"other options"});
  fs::remove_all(dir);
}

// Object-free twins: object_free_frames of each test scan (the finder's false finds),
// hard_negative_frames of each training scan (its hard negatives), none of the validation scans.
TEST(CorpusRun, ObjectFreeTwinsGoToTheTestAndTrainingScansAsAskedFor) {
  const fs::path dir = fs::temp_directory_path() / ("keypose_corpus_free_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  CorpusOptions o = tiny(dir);
  o.objects = {"bottle"};
  o.poses = 1;
  o.object_free_frames = 1;
  o.hard_negative_frames = 2;
  const CorpusResult r = make_corpus(o);
  std::ifstream in(r.split);
  const nlohmann::json split = nlohmann::json::parse(in);
  const std::map<std::string, int> want{{"train", 2}, {"val", 0}, {"test_texture", 1}, {"test_instance", 1}};
  int total = 0;
  for (const auto& [set, frames] : want) {
    ASSERT_TRUE(split["sets"].contains(set)) << set;
    for (const auto& rel : split["sets"][set]) {
      const fs::path free = dir / rel.get<std::string>() / kObjectFreeFolder;
      int images = 0;
      if (fs::exists(free))
        for ([[maybe_unused]] const auto& e : fs::directory_iterator(free)) ++images;
      EXPECT_EQ(images, 2 * frames) << rel;
      total += frames;
    }
  }
  EXPECT_EQ(r.object_free, total);
  o.hard_negative_frames = 3;
  test::expect_error([&] { make_corpus(o); }, {"hard-negative frames 3", "0..2"});
  fs::remove_all(dir);
}

// A texture image that cannot be decoded fails the run in seconds, naming the file, on several
// threads, and leaves no half-written scan behind.
TEST(CorpusRun, ACorruptTextureImageFailsFastNamingIt) {
  const fs::path dir = fs::temp_directory_path() / ("keypose_corpus_corrupt_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const fs::path bad = fs::temp_directory_path() / ("keypose_corrupt_texture_" + std::to_string(::getpid()) + ".png");
  { std::ofstream(bad) << "\x89PNG but not really"; }
  CorpusOptions o = tiny(dir);
  o.objects = {"bottle"};
  o.texture_images = {bad.string()};
  o.threads = 3;
  const auto t0 = std::chrono::steady_clock::now();
  test::expect_error([&] { make_corpus(o); }, {bad.filename().string(), "cannot read the texture image"});
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 60.0);
  if (fs::exists(dir)) {
    for (const auto& e : fs::recursive_directory_iterator(dir)) {
      EXPECT_FALSE(e.path().string().ends_with(".partial")) << e.path();
    }
  }
  fs::remove_all(dir);
  fs::remove(bad);
}

TEST(CorpusRun, BadOptionsGiveClearErrors) {
  const fs::path dir = fs::temp_directory_path() / ("keypose_corpus_bad_" + std::to_string(::getpid()));
  CorpusOptions o = tiny(dir);
  o.objects = {"teapot"};
  test::expect_error([&] { make_corpus(o); }, {"unknown object 'teapot'"});
  o = tiny(dir);
  o.heldout_instances = 2;
  test::expect_error([&] { make_corpus(o); }, {"at least one of the 2 instances"});
  o = tiny(dir);
  o.test_textures = 2;
  o.val_textures = 2;
  test::expect_error([&] { make_corpus(o); }, {"leave none of the 4"});
  o = tiny(dir);
  o.texture_images = {"/nonexistent/texture.png"};
  test::expect_error([&] { make_corpus(o); }, {"/nonexistent/texture.png"});
  o = tiny(dir);
  o.scene = "studio";
  test::expect_error([&] { make_corpus(o); }, {"scene 'studio' unknown: use booth or room"});
  o = tiny(dir);
  o.max_haze = 1.5;
  test::expect_error([&] { make_corpus(o); }, {"max haze 1.5 must be 0..1"});
  o = tiny(dir);
  o.faded_mats = -0.5;
  test::expect_error([&] { make_corpus(o); }, {"faded mats -0.5 must be a share, 0..1"});
  EXPECT_FALSE(fs::exists(dir)) << "a refused corpus writes nothing";
}

}  // namespace
}  // namespace kp::synth
