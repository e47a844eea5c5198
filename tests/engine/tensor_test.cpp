// Tensors, memory and recording: views, uploads ordered with recorded work, the sub-allocator,
// and tensors larger than lavapipe's 128 MiB maxStorageBufferRange through every op family.
#include "engine/ops/batchnorm.h"
#include "engine/ops/concat.h"
#include "engine/ops/conv2d.h"
#include "engine/ops/pointwise.h"
#include "engine/ops/reduce.h"
#include "engine/ops/spatial.h"
#include "tests/engine/test_util.h"

namespace kp::test {
namespace {

TEST(Tensor, BatchSliceIsAView) {
  const auto v = random_values(3 * 2 * 4);
  Tensor t = Tensor::from(ctx(), {3, 2, 4}, v);
  Tensor s = t.slice(1, 2);
  EXPECT_EQ(s.shape(), Shape({2, 2, 4}));
  auto got = s.download();
  EXPECT_EQ(got, std::vector<float>(v.begin() + 8, v.end()));
  s.fill(7.0f);  // writes through to t
  auto all = t.download();
  for (std::size_t i = 8; i < all.size(); ++i) EXPECT_EQ(all[i], 7.0f);
  EXPECT_EQ(all[0], v[0]);
}

TEST(Tensor, UploadIsOrderedAfterRecordedWork) {
  Tensor a = Tensor::from(ctx(), {4}, std::vector<float>{1, 2, 3, 4});
  Tensor b = ops::scale(a, 2.0f);                // recorded, not yet run
  a.upload(std::vector<float>{10, 20, 30, 40});  // must not overtake the recorded scale
  Tensor c = ops::scale(a, 2.0f);
  EXPECT_EQ(b.download(), (std::vector<float>{2, 4, 6, 8}));
  EXPECT_EQ(c.download(), (std::vector<float>{20, 40, 60, 80}));
}

TEST(Memory, ReleasedTensorsAreReused) {
  ctx().flush();
  const auto before = ctx().memory_stats();
  for (int i = 0; i < 50; ++i) {
    Tensor t = Tensor::empty(ctx(), {1 << 18});  // 1 MiB
    t.fill(1.0f);
    ctx().flush();
  }
  const auto after = ctx().memory_stats();
  EXPECT_EQ(after.in_use, before.in_use);
  EXPECT_LE(after.reserved, before.reserved + (64u << 20));
}

TEST(Memory, TemporariesLiveUntilTheirWorkIsDone) {
  // The intermediate of b is dropped by the host before the GPU runs; the stream keeps it alive.
  Tensor a = Tensor::from(ctx(), {3}, std::vector<float>{1, 2, 3});
  Tensor c;
  {
    Tensor b = ops::scale(a, 3.0f);
    c = ops::add(b, a);
  }
  EXPECT_EQ(c.download(), (std::vector<float>{4, 8, 12}));
}

TEST(Memory, DroppedTemporariesAreReusedWithinOneRecording) {
  // acc <- acc / 2 + u_i, 16 times in one recording. Each iteration's temporaries die while their
  // commands are only recorded; their memory must serve the next iteration (behind a barrier, and
  // the host upload of u_i must not land in memory that a recorded command still reads).
  ctx().flush();
  ctx().reset_peak_memory();
  const auto base = ctx().memory_stats().in_use;
  const std::int64_t n = 1 << 20;  // 4 MiB per tensor
  const int steps = 16;
  std::vector<float> expect = random_values(n);
  Tensor acc = Tensor::from(ctx(), {n}, expect);
  const auto submits = ctx().stream().submits();
  for (int i = 0; i < steps; ++i) {
    const std::vector<float> u = random_values(n);
    Tensor half = ops::scale(acc, 0.5f);
    acc = ops::add(half, Tensor::from(ctx(), {n}, u));
    for (std::int64_t j = 0; j < n; ++j) expect[j] = expect[j] * 0.5f + u[j];
  }
  EXPECT_EQ(ctx().stream().submits(), submits) << "the loop must stay one recording";
  const auto peak = ctx().memory_stats().peak - base;
  EXPECT_EQ(acc.download(), expect);
  // Without reuse the loop holds 3 tensors per iteration (48); with it, a handful.
  EXPECT_LE(peak, 6u * 4u * (1u << 20)) << "peak " << peak / (1 << 20) << " MiB";
}

// 200 MiB tensors exceed maxStorageBufferRange (128 MiB on lavapipe); kernels address them through
// buffer device addresses. Checked at sampled elements against the reference definitions.
TEST(LargeTensors, EveryOpFamilyHandles200MiB) {
  const std::int64_t n = 200ll * 1024 * 1024 / 4;  // elements in 200 MiB
  const std::int64_t c = 4, h = 1024, w = n / (c * h);
  const Shape s{1, c, h, w};
  std::vector<float> host(static_cast<std::size_t>(s.numel()));
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (auto& v : host) v = u(rng);
  Tensor x = Tensor::from(ctx(), s, host);
  ASSERT_GT(x.bytes(), ctx().info().max_storage_buffer_range > 0
                           ? std::min<std::uint64_t>(ctx().info().max_storage_buffer_range, 150u << 20)
                           : 0);
  std::uniform_int_distribution<std::int64_t> pick(0, s.numel() - 1);
  auto at = [&](std::int64_t i) { return host[static_cast<std::size_t>(i)]; };

  // Elementwise.
  Tensor y = ops::leaky_relu(x, 0.1f);
  // Convolution (4 -> 1 channel, dilation 3) and its weight gradient.
  const std::vector<float> wv = random_values(c * 9);
  Tensor wt = Tensor::from(ctx(), {1, c, 3, 3}, wv);
  Tensor conv = ops::conv2d(x, wt, {}, 3);
  // Batch norm statistics, softmax and the integral head over huge maps, a whole-tensor sum.
  ops::BatchNormArgs bn{Tensor(), Tensor::zeros(ctx(), {c}), Tensor::zeros(ctx(), {c}), Tensor::full(ctx(), {c}, 1.0f)};
  Tensor normed = Tensor::empty(ctx(), s);
  const auto saved = ops::batch_norm_train(x, bn, normed);
  Tensor prob = ops::spatial_softmax(x);
  Tensor uv = ops::expect_grid(prob);
  Tensor total = ops::sum(x);
  Tensor cat = ops::concat_channels({x.reshape({1, c, h, w}), x});  // 400 MiB
  // Weight gradient over 13M pixels: several slices of chunks accumulate into dw.
  Tensor gy = Tensor::empty(ctx(), {1, 1, h, w});
  ops::copy_channels(x, 1, {gy}, 0, 1);  // dy = channel 1 of x
  Tensor dw = Tensor::empty(ctx(), {1, c, 3, 3});
  ops::conv2d_backward_weight(x, gy, 2, {dw});

  const auto yv = y.download(), cv = conv.download(), nv = normed.download(), pv = prob.download(),
             catv = cat.download();
  for (int k = 0; k < 200; ++k) {
    const std::int64_t i = pick(rng);
    EXPECT_FLOAT_EQ(yv[static_cast<std::size_t>(i)], at(i) > 0 ? at(i) : 0.1f * at(i));
    EXPECT_FLOAT_EQ(catv[static_cast<std::size_t>(i + s.numel())], at(i));
    const std::int64_t yy = (i / w) % h, xx = i % w;
    double ref = 0;
    for (std::int64_t ci = 0; ci < c; ++ci)
      for (int ky = 0; ky < 3; ++ky)
        for (int kx = 0; kx < 3; ++kx) {
          const std::int64_t sy = yy + (ky - 1) * 3, sx = xx + (kx - 1) * 3;
          if (sy < 0 || sy >= h || sx < 0 || sx >= w) continue;
          ref += wv[static_cast<std::size_t>((ci * 3 + ky) * 3 + kx)] * at((ci * h + sy) * w + sx);
        }
    EXPECT_NEAR(cv[static_cast<std::size_t>((yy * w) + xx)], ref, 1e-4);
  }
  // Channel statistics and the softmax normaliser, in double on the host.
  const auto mean = saved.mean.download(), uvv = uv.download();
  double grand = 0;
  for (std::int64_t ch = 0; ch < c; ++ch) {
    double sum = 0, mx = -1e30, z = 0, su = 0, var = 0;
    const std::int64_t base = ch * h * w;
    for (std::int64_t i = 0; i < h * w; ++i) {
      sum += at(base + i);
      mx = std::max<double>(mx, at(base + i));
    }
    const double m = sum / static_cast<double>(h * w);
    for (std::int64_t i = 0; i < h * w; ++i) {
      const double e = std::exp(at(base + i) - mx);
      z += e;
      su += e * static_cast<double>(i % w);
      var += (at(base + i) - m) * (at(base + i) - m);
    }
    var /= static_cast<double>(h * w);
    grand += sum;
    EXPECT_NEAR(mean[static_cast<std::size_t>(ch)], sum / static_cast<double>(h * w), 1e-5);
    EXPECT_NEAR(uvv[static_cast<std::size_t>(2 * ch)], su / z, 1e-2 * w / 100);
    const std::int64_t i = base + pick(rng) % (h * w);
    EXPECT_NEAR(pv[static_cast<std::size_t>(i)], std::exp(at(i) - mx) / z, 1e-6 / static_cast<double>(h * w) * 50);
    const double normed_ref = (at(i) - m) / std::sqrt(var + static_cast<double>(bn.eps));
    EXPECT_NEAR(nv[static_cast<std::size_t>(i)], normed_ref, 1e-4 * (1 + std::abs(normed_ref)));
  }
  EXPECT_NEAR(total.download()[0], grand, 1e-3 * std::sqrt(static_cast<double>(n)));
  const auto dwv = dw.download();
  for (std::int64_t ci = 0; ci < c; ci += 3) {
    for (int t = 0; t < 9; t += 4) {
      const int ky = t / 3, kx = t % 3;
      double ref = 0;
      for (std::int64_t yy = 0; yy < h; ++yy)
        for (std::int64_t xx = 0; xx < w; ++xx) {
          const std::int64_t sy = yy + (ky - 1) * 2, sx = xx + (kx - 1) * 2;
          if (sy < 0 || sy >= h || sx < 0 || sx >= w) continue;
          ref += static_cast<double>(at((1 * h + yy) * w + xx)) * at((ci * h + sy) * w + sx);
        }
      EXPECT_NEAR(dwv[static_cast<std::size_t>(ci * 9 + t)], ref, 1e-4 * std::abs(ref) + 1.0)
          << "dw ci " << ci << " tap " << t;
    }
  }
}

}  // namespace
}  // namespace kp::test
