// The reference YAML configs load into the typed config; unknown keys are reported and bad
// values named. The loader builds deterministic batches on threads from the real sample.
#include <gtest/gtest.h>

#include <memory>
#include <numeric>

#include "core/error.h"
#include "keypose/data/loader.h"
#include "tests/expect_error.h"

namespace kp {
namespace {

const std::filesystem::path kData = KEYPOSE_TEST_DATA;

TEST(Config, ReferenceConfigsLoad) {
  const LoadedConfig c = load_config(kData / "reference_configs/bottle_0_t5.yaml");
  EXPECT_TRUE(c.warnings.empty()) << c.warnings[0];
  ASSERT_EQ(c.files.size(), 2u);  // the file and its default_file
  const TrainConfig& t = c.config;
  EXPECT_EQ(t.batch_size, 32);
  EXPECT_EQ(t.steps, 80000);
  EXPECT_EQ(t.learning_rate, (std::vector<double>{20000, 70000, 0.001, 0.0005, 0.0005, 0.0001, 0.00001, 0.000005}));
  EXPECT_EQ(t.dset_dir, "tfrecords/bottle_0_756x424_fl400_t5/tfrecords");
  EXPECT_EQ(t.model.num_filters, 48);
  EXPECT_DOUBLE_EQ(t.model.bn_momentum, 0.999);
  EXPECT_DOUBLE_EQ(t.model.bn_eps, 1e-8);
  EXPECT_FALSE(t.model.bn_scale);
  EXPECT_DOUBLE_EQ(t.model.loss_proj, 2.5);
  EXPECT_EQ(t.model.loss_proj_step, (std::vector<double>{5000, 10000}));
  EXPECT_DOUBLE_EQ(t.model.loss_prob, 0.001);
  EXPECT_TRUE(t.model.use_regress);
  EXPECT_TRUE(t.model.use_stereo);
  EXPECT_EQ(t.model.sym, (std::vector<int>{0}));
  EXPECT_EQ(t.model.crop_width, 180);
  EXPECT_EQ(t.model.crop_offset, 30);
  EXPECT_DOUBLE_EQ(t.augment.rot_x_deg, 5);
  EXPECT_DOUBLE_EQ(t.augment.noise, 4);
  EXPECT_DOUBLE_EQ(t.augment.blur_max, 4);
  EXPECT_DOUBLE_EQ(t.augment.occ_fraction, 0.2);
  EXPECT_EQ(trunk_dilations(t.model), (std::vector<int>{1, 1, 2, 4, 8, 16, 32, 1, 2, 4, 8, 16, 32, 1}));
}

// Every shipped recipe (configs/*.yaml, the studies' too) loads without a warning; the paper's two
// differ only in width and match the reference's training schedule.
TEST(Config, ShippedConfigsLoadCleanly) {
  const std::filesystem::path dir = kData.parent_path().parent_path() / "configs";
  int loaded = 0;
  for (const auto& f : std::filesystem::directory_iterator(dir)) {
    if (f.path().extension() != ".yaml") continue;
    const LoadedConfig c = load_config(f.path());
    EXPECT_TRUE(c.warnings.empty()) << f.path() << ": " << c.warnings[0];
    ++loaded;
  }
  EXPECT_GE(loaded, 3) << "no shipped configs in " << dir;
  const TrainConfig inst = load_config(dir / "instance_48.yaml").config,
                    cat = load_config(dir / "category_64.yaml").config;
  const TrainConfig ref = load_config(kData / "reference_configs/bottle_0_t5.yaml").config;
  EXPECT_EQ(inst.model.num_filters, 48);
  EXPECT_EQ(cat.model.num_filters, 64);
  EXPECT_EQ(inst.learning_rate, ref.learning_rate);
  EXPECT_EQ(inst.steps, ref.steps);
  EXPECT_EQ(trunk_dilations(inst.model), trunk_dilations(ref.model));
  TrainConfig widened = inst;
  widened.model.num_filters = 64;
  EXPECT_EQ(to_yaml(widened), to_yaml(cat));
}

// A typo is an error naming the file, the line and the closest known key (issue 33: `num_filter:
// 16` silently trained the 48-channel model); --lenient reads such a file with warnings instead.
TEST(Config, UnknownKeysAreErrorsWithTheClosestKnownKey) {
  const std::string yaml = "batch_size: 8\nmodel_params:\n  num_filter: 16\nbatchsize: 4\n";
  test::expect_error([&] { parse_config(yaml, "x.yaml", "."); },
                     {"x.yaml:3: unknown key 'model_params.num_filter'; did you mean 'model_params.num_filters'?"});
  test::expect_error([] { parse_config("batchsize: 4\n", "x.yaml", "."); },
                     {"x.yaml:1: unknown key 'batchsize'; did you mean 'batch_size'?", "--lenient"});
  test::expect_error([] { parse_config("zzzzqqq: 1\n", "x.yaml", "."); },
                     {"unknown key 'zzzzqqq'; the keys here are batch_size, "});

  const LoadedConfig c = parse_config(yaml, "x.yaml", ".", true);
  EXPECT_EQ(c.config.batch_size, 8);
  EXPECT_EQ(c.config.model.num_filters, TrainConfig{}.model.num_filters) << "the unknown key is ignored";
  ASSERT_EQ(c.warnings.size(), 2u);
  const std::string all = c.warnings[0] + "\n" + c.warnings[1];
  EXPECT_NE(all.find("did you mean 'batch_size'? (ignored: --lenient)"), std::string::npos) << all;
  EXPECT_NE(all.find("unknown key 'model_params.num_filter'"), std::string::npos) << all;
}

TEST(Config, BadValuesNameFileAndKey) {
  auto expect = [](const std::string& yaml, std::initializer_list<const char*> parts) {
    try {
      parse_config(yaml, "bad.yaml", ".");
      ADD_FAILURE() << "no error for " << yaml;
    } catch (const Error& e) {
      for (const char* p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
    }
  };
  expect("batch_size: many\n", {"bad.yaml", "batch_size", "integer", "many"});
  expect("model_params:\n  rot: [5, 3, 0]\n", {"model_params.rot", "x axis"});
  expect("model_params:\n  gamma: [1.2, 0.8]\n", {"model_params.gamma", "min <= max"});
  expect("model_params:\n  shear: [0.1]\n", {"model_params.shear", "not implemented"});
  expect("model_params: [1, 2\n", {"bad.yaml:"});
  expect("model_params:\n  loss_disparity: 0\n", {"model_params.loss_disparity", "positive"});
  expect("default_file: nowhere/none\n", {"default_file", "nowhere/none"});
  expect("model_params:\n  use_regress: False\n  loss_find: 1\n  find_target: outline\n",
         {"model_params.find_target", "centroid or mask"});
  expect("model_params:\n  find_target: mask\n", {"model_params.find_target", "set loss_find"});
  expect("model_params:\n  network: pointnet\n", {"model_params.network", "keypose or densefusion"});
  expect("model_params:\n  network: densefusion\n  depth: lidar\n", {"model_params.depth", "opaque", "sensor"});
  expect("model_params:\n  depth: opaque\n", {"model_params.depth", "network: densefusion"});
  expect("model_params:\n  num_points: 100\n", {"model_params.num_points", "network: densefusion"});
  expect("model_params:\n  network: densefusion\n  num_points: 0\n", {"model_params.num_points", "1 to 20000"});
  expect("model_params:\n  network: densefusion\n  global_features: 100\n",
         {"model_params.global_features", "multiple of 32"});
  expect("model_params:\n  network: densefusion\n  use_regress: False\n  loss_find: 1\n",
         {"model_params.loss_find", "densefusion has none"});
}

TEST(Config, ExplicitDilationsAndSwitches) {
  const auto c =
      parse_config("model_params:\n  dilations: [1, 2, 1]\n  gamma: []\n  mirror: true\n  rot: []\n", "x", ".");
  EXPECT_EQ(trunk_dilations(c.config.model), (std::vector<int>{1, 2, 1}));
  EXPECT_DOUBLE_EQ(c.config.augment.gamma_min, 1.0);
  EXPECT_DOUBLE_EQ(c.config.augment.gamma_max, 1.0);
  EXPECT_TRUE(c.config.augment.mirror);
  EXPECT_DOUBLE_EQ(c.config.augment.rot_x_deg, 0.0);
  EXPECT_DOUBLE_EQ(c.config.model.loss_disparity, 1.0);
  EXPECT_DOUBLE_EQ(parse_config("model_params:\n  loss_disparity: 8\n", "x", ".").config.model.loss_disparity, 8.0);
  EXPECT_EQ(c.config.model.find_target, ModelConfig::FindTarget::centroid);
  TrainConfig mask =
      parse_config("model_params:\n  use_regress: False\n  loss_find: 1\n  find_target: mask\n", "x", ".").config;
  EXPECT_EQ(mask.model.find_target, ModelConfig::FindTarget::mask);
  EXPECT_EQ(parse_config(to_yaml(mask), "x", ".").config.model.find_target, ModelConfig::FindTarget::mask);
  mask.model.loss_find = 0;  // a later file switched the finder off: the written config must still read
  EXPECT_NO_THROW(parse_config(to_yaml(mask), "x", "."));
  const TrainConfig df = parse_config(
                             "model_params:\n  network: densefusion\n  depth: opaque\n  num_points: 64\n"
                             "  global_features: 256\n",
                             "x", ".")
                             .config;
  EXPECT_TRUE(df.model.reads_depth());
  const TrainConfig back = parse_config(to_yaml(df), "x", ".").config;
  EXPECT_EQ(back.model.network, ModelConfig::Network::densefusion);
  EXPECT_EQ(back.model.depth, tod::DepthSource::opaque);
  EXPECT_EQ(back.model.num_points, 64);
  EXPECT_EQ(back.model.global_features, 256);
  EXPECT_FALSE(parse_config(to_yaml(c.config), "x", ".").config.model.reads_depth());
}

TEST(Loader, TrainingBatchesAreDeterministicWhateverTheThreads) {
  const tod::Dataset d = tod::read_dataset({kData / "tod_sample"});
  TrainConfig cfg;
  tod::LoaderOptions o;
  o.batch_size = 4;
  o.seed = 9;
  std::vector<tod::HostBatch> runs[2];
  for (int threads : {1, 2}) {
    o.threads = threads;
    tod::Loader l(d, cfg, o);
    for (int b = 0; b < 3; ++b) runs[threads - 1].push_back(*l.next());
  }
  for (int b = 0; b < 3; ++b) {
    const auto& x = runs[0][b];
    const auto& y = runs[1][b];
    ASSERT_EQ(x.size, 4);
    EXPECT_EQ(x.images, y.images) << "batch " << b;
    EXPECT_EQ(x.uvd, y.uvd);
    EXPECT_EQ(x.sources, y.sources);
    EXPECT_EQ(x.images.size(), 4u * 6 * 120 * 180);
    EXPECT_EQ(x.proj.size(), 4u * 5 * 16);
    EXPECT_EQ(x.proj_uv.size(), 4u * 5 * 2 * 2);
  }
  EXPECT_NE(runs[0][0].images, runs[0][1].images);
}

// Data-parallel training: N shards of batch b are, side by side, exactly the batch of N x b, with
// a cache that holds the dataset and with one that does not (the sliding window).
TEST(Loader, ShardsTogetherAreTheWholeBatch) {
  const tod::Dataset d = tod::read_dataset({kData / "tod_sample"});
  TrainConfig cfg;
  const std::size_t frame_bytes = static_cast<std::size_t>(cfg.model_camera.width) * cfg.model_camera.height * 6;
  for (const std::size_t cache : {std::size_t{1} << 30, 2 * frame_bytes}) {
    tod::LoaderOptions o;
    o.seed = 3;
    o.cache_bytes = cache;
    o.batch_size = 6;
    tod::Loader whole(d, cfg, o);
    o.batch_size = 2;
    o.shards = 3;
    std::vector<std::unique_ptr<tod::Loader>> shards;
    for (int r = 0; r < 3; ++r) {
      o.shard = r;
      shards.push_back(std::make_unique<tod::Loader>(d, cfg, o));
    }
    for (int b = 0; b < 3; ++b) {
      const tod::HostBatch w = *whole.next();
      tod::HostBatch joined;
      for (auto& s : shards) {
        const tod::HostBatch part = *s->next();
        ASSERT_EQ(part.size, 2);
        joined.images.insert(joined.images.end(), part.images.begin(), part.images.end());
        joined.uvd.insert(joined.uvd.end(), part.uvd.begin(), part.uvd.end());
        joined.proj.insert(joined.proj.end(), part.proj.begin(), part.proj.end());
        joined.crop_origin.insert(joined.crop_origin.end(), part.crop_origin.begin(), part.crop_origin.end());
        joined.sources.insert(joined.sources.end(), part.sources.begin(), part.sources.end());
      }
      EXPECT_EQ(joined.sources, w.sources) << "batch " << b << ", cache " << cache;
      EXPECT_EQ(joined.images, w.images) << "batch " << b << ", cache " << cache;
      EXPECT_EQ(joined.uvd, w.uvd);
      EXPECT_EQ(joined.proj, w.proj);
      EXPECT_EQ(joined.crop_origin, w.crop_origin);
    }
  }
  tod::LoaderOptions bad;
  bad.shards = 2;
  bad.shard = 2;
  EXPECT_THROW(tod::Loader(d, cfg, bad), Error);
}

TEST(Loader, EvaluationWalksEveryFrameOnceAtTheCentroid) {
  const tod::Dataset d = tod::read_dataset({kData / "tod_sample"});
  tod::LoaderOptions o;
  o.batch_size = 2;
  o.training = false;
  tod::Loader l(d, TrainConfig{}, o);
  std::vector<std::string> seen;
  while (auto b = l.next()) {
    for (int i = 0; i < b->size; ++i) {
      seen.push_back(b->sources[static_cast<std::size_t>(i)]);
      // At the centroid without dither: the keypoints' mean sits 120 px from the left edge.
      const float u = (b->uvd[static_cast<std::size_t>(i * 6)] + b->uvd[static_cast<std::size_t>(i * 6 + 3)]) / 2;
      EXPECT_NEAR(u, 120.0f, 0.5f);
    }
  }
  EXPECT_EQ(seen, (std::vector<std::string>{"bottle_0/texture_5_pose_0/000001", "bottle_0/texture_5_pose_0/000002",
                                            "bottle_0/texture_5_pose_0/000003"}));
  EXPECT_FALSE(l.next());
  EXPECT_EQ(l.stats().cache.misses, 3u);
}

TEST(Loader, ABadFrameSurfacesAsAnErrorNamingIt) {
  const auto dir = std::filesystem::temp_directory_path() / "keypose_loader_bad";
  std::filesystem::remove_all(dir);
  std::filesystem::copy(kData / "tod_sample", dir, std::filesystem::copy_options::recursive);
  const auto png = dir / "bottle_0/texture_5_pose_0/000002_L.png";
  std::filesystem::permissions(png, std::filesystem::perms::owner_write, std::filesystem::perm_options::add);
  std::filesystem::resize_file(png, 100);  // truncated
  const tod::Dataset d = tod::read_dataset({dir});
  tod::LoaderOptions o;
  o.batch_size = 3;
  o.training = false;
  tod::Loader l(d, TrainConfig{}, o);
  try {
    l.next();
    ADD_FAILURE() << "no error";
  } catch (const Error& e) { EXPECT_NE(std::string(e.what()).find("000002_L.png"), std::string::npos) << e.what(); }
  std::filesystem::remove_all(dir);
}

// The finder's mask target (find_target: mask): training batches carry every crop's mask (the
// sample's masks are drawn where the object is: the bottle covers part of each crop); a training
// frame without its mask stops the loader before the first batch, naming the frame and the file,
// and one of another size than its image names the file; validation (jittered or not) needs none.
TEST(Loader, TheMaskTargetLoadsEveryFramesMaskOrNamesTheMissingOne) {
  TrainConfig cfg =
      parse_config("model_params:\n  use_regress: False\n  loss_find: 1\n  find_target: mask\n  negative_crops: 0\n",
                   "x", ".")
          .config;
  const tod::Dataset d = tod::read_dataset({kData / "tod_sample"});
  tod::LoaderOptions o;
  o.batch_size = 3;
  o.masks = true;  // the trainer's loader
  {
    tod::Loader l(d, cfg, o);
    const tod::HostBatch b = *l.next();
    ASSERT_EQ(b.mask.size(), static_cast<std::size_t>(3 * b.height * b.width));
    for (int s = 0; s < 3; ++s) {
      const auto first = b.mask.begin() + static_cast<std::ptrdiff_t>(s) * b.height * b.width;
      const double area = std::accumulate(first, first + b.height * b.width, 0.0);
      EXPECT_GT(area, 0.02 * b.height * b.width) << "sample " << s << ": the bottle is in the crop";
      EXPECT_LT(area, 0.9 * b.height * b.width) << "sample " << s;
    }
  }
  const auto dir = std::filesystem::temp_directory_path() / "keypose_loader_no_mask";
  std::filesystem::remove_all(dir);
  std::filesystem::copy(kData / "tod_sample", dir, std::filesystem::copy_options::recursive);
  const auto frame = dir / "bottle_0/texture_5_pose_0";
  tod::write_image(frame / "000001_mask.png", cv::Mat::zeros(360, 640, CV_8U));
  {
    const tod::Dataset with_small = tod::read_dataset({dir});
    tod::Loader small(with_small, cfg, o);
    test::expect_error([&] { small.next(); }, {"000001_mask.png", "640x360", "1280x720"});
  }
  std::filesystem::remove(frame / "000002_mask.png");
  const tod::Dataset without = tod::read_dataset({dir});
  test::expect_error([&] { tod::Loader l(without, cfg, o); },
                     {"texture_5_pose_0", "000002_mask.png", "find_target: mask"});
  o.masks = false;  // validation's loader, jittered (training: true) or not
  tod::Loader jittered(without, cfg, o);
  EXPECT_TRUE(jittered.next().has_value());
  o.training = false;
  tod::Loader eval(without, cfg, o);
  EXPECT_TRUE(eval.next().has_value());
  std::filesystem::remove_all(dir);
}

// A network that reads depth: every batch carries its crops' points (in the crop, in front of the
// camera, at the sample's pixels); a frame without its depth image stops the loader before the
// first batch, training and evaluation alike, naming the file.
TEST(Loader, DepthPointsLoadForEveryFrameOrTheMissingFileIsNamed) {
  const TrainConfig cfg =
      parse_config("model_params:\n  network: densefusion\n  depth: sensor\n  num_points: 50\n", "x", ".").config;
  const auto dir = std::filesystem::temp_directory_path() / "keypose_loader_depth";
  std::filesystem::remove_all(dir);
  std::filesystem::copy(kData / "tod_sample", dir, std::filesystem::copy_options::recursive);
  const auto seq = dir / "bottle_0/texture_5_pose_0";
  for (const char* id : {"000001", "000002", "000003"}) {
    cv::Mat z(720, 1280, CV_32F);
    cv::randu(z, 0.5, 0.8);
    tod::write_depth(tod::depth_path(seq, id, tod::DepthSource::sensor), z);
  }
  tod::LoaderOptions o;
  o.batch_size = 3;
  for (const bool training : {true, false}) {
    o.training = training;
    const tod::Dataset d = tod::read_dataset({dir});
    tod::Loader l(d, cfg, o);
    const tod::HostBatch b = *l.next();
    ASSERT_EQ(b.num_points, 50);
    ASSERT_EQ(b.points.size(), static_cast<std::size_t>(3 * 50 * 3));
    ASSERT_EQ(b.point_pixels.size(), static_cast<std::size_t>(3 * 50));
    for (int px : b.point_pixels) EXPECT_TRUE(px >= 0 && px < b.width * b.height) << px;
    for (std::size_t i = 0; i < b.points.size(); i += 3) {
      EXPECT_GT(b.points[i + 2], 0.4f) << "in front of the camera, near the depth drawn";
      EXPECT_LT(b.points[i + 2], 0.9f);
    }
  }
  std::filesystem::remove(tod::depth_path(seq, "000002", tod::DepthSource::sensor));
  const tod::Dataset without = tod::read_dataset({dir});
  for (const bool training : {true, false}) {
    o.training = training;
    test::expect_error([&] { tod::Loader l(without, cfg, o); }, {"000002_Dt.exr", "missing", "depth: sensor"});
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace kp
