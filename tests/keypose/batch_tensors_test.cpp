// A loader batch reaches the device unchanged, with the documented shapes.
#include <gtest/gtest.h>

#include "keypose/batch_tensors.h"
#include "keypose/data/loader.h"

namespace kp {
namespace {

TEST(BatchTensors, UploadKeepsValuesAndShapes) {
  const tod::Dataset d = tod::read_dataset({std::filesystem::path(KEYPOSE_TEST_DATA) / "tod_sample"});
  tod::LoaderOptions o;
  o.batch_size = 2;
  tod::Loader loader(d, TrainConfig{}, o);
  const tod::HostBatch b = *loader.next();
  Context ctx(ContextOptions{.poison_new_tensors = true});  // an unwritten element reads NaN
  const BatchTensors t = upload_batch(ctx, b);
  EXPECT_EQ(t.images.shape(), Shape({2, 6, 120, 180}));
  EXPECT_EQ(t.proj_uv.shape(), Shape({2, 5, 2, 2}));
  EXPECT_EQ(t.images.download(), b.images);
  EXPECT_EQ(t.uvd.download(), b.uvd);
  EXPECT_EQ(t.proj.download(), b.proj);
  EXPECT_EQ(t.proj_valid.download(), b.proj_valid);
}

}  // namespace
}  // namespace kp
