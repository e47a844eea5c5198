// Data-parallel pieces of the engine, with ranks as threads of this process (each its own
// Context, an in-memory Collective between them): synchronized batch norm on shards of a batch
// against the CPU reference on the whole batch, the gradient averaging, and which GPU a rank takes.
#include "engine/collective.h"

#include <barrier>
#include <cstdlib>
#include <thread>

#include "engine/device_info.h"
#include "engine/ops/batchnorm.h"
#include "tests/engine/test_util.h"

namespace kp::test {
namespace {

// Ranks on threads: each allreduce puts every rank's values in its slot, and every rank sums
// the slots in rank order (so all get bitwise the same sums, as MPI's reductions give).
class ThreadGroup {
 public:
  explicit ThreadGroup(int size) : slots_(static_cast<std::size_t>(size)), arrive_(size), leave_(size) {}

  class Rank : public Collective {
   public:
    Rank(ThreadGroup& g, int rank) : g_(g), rank_(rank) {}
    int rank() const override { return rank_; }
    int size() const override { return static_cast<int>(g_.slots_.size()); }
    void allreduce_sum(std::span<float> values) override {
      g_.slots_[static_cast<std::size_t>(rank_)].assign(values.begin(), values.end());
      g_.arrive_.arrive_and_wait();
      for (std::size_t i = 0; i < values.size(); ++i) {
        float s = 0;
        for (const auto& slot : g_.slots_) s += slot.at(i);
        values[i] = s;
      }
      ++calls;
      g_.leave_.arrive_and_wait();  // nobody overwrites a slot that another still reads
    }
    int calls = 0;

   private:
    ThreadGroup& g_;
    int rank_;
  };

  // Runs body(rank) on `size` threads, each with its own Context; rethrows a failure.
  template <class Body>
  void run(Body body) {
    std::vector<std::thread> threads;
    std::vector<std::exception_ptr> errors(slots_.size());
    for (int r = 0; r < static_cast<int>(slots_.size()); ++r)
      threads.emplace_back([&, r] {
        try {
          Rank rank(*this, r);
          body(rank);
        } catch (...) { errors[static_cast<std::size_t>(r)] = std::current_exception(); }
      });
    for (auto& t : threads) t.join();
    for (auto& e : errors)
      if (e) std::rethrow_exception(e);
  }

 private:
  std::vector<std::vector<float>> slots_;
  std::barrier<> arrive_, leave_;
};

// Rows [begin, begin + count) of dimension 0.
ref::Array rows(const ref::Array& a, std::int64_t begin, std::int64_t count) {
  const std::int64_t inner = a.numel() / a.dim(0);
  ref::Array out({count, a.dim(1), a.dim(2), a.dim(3)});
  std::copy(a.v.begin() + begin * inner, a.v.begin() + (begin + count) * inner, out.v.begin());
  return out;
}

Tensor upload(Context& c, const ref::Array& a) { return Tensor::from(c, a.shape, a.to_float()); }

TEST(SyncBatchNorm, ShardsNormalizeAndBackpropagateAsTheWholeBatch) {
  const int ranks = 2;
  const Shape whole{6, 5, 4, 6};
  const std::int64_t c = whole[1], per = whole[0] / ranks;
  const double eps = static_cast<float>(1e-5), momentum = static_cast<float>(0.9);
  auto x = random_array(whole, 2.0f);
  for (auto& v : x.v) v += 0.5;
  x = float_exact(std::move(x));
  const auto beta = random_array({c}), dy = random_array(whole);
  auto rm = random_array({c}), rv = random_array({c});
  for (auto& v : rv.v) v = std::abs(v) + 0.5;
  rv = float_exact(std::move(rv));
  const ref::Array rm0 = rm, rv0 = rv;
  const auto bounds = batch_norm_train_bounds(x, nullptr, beta, eps, dy, &rm0, &rv0, momentum);
  // A rank's part of a whole-batch bound; its dx is `ranks` times the whole's (an exact scaling).
  auto part = [&](const Fp32Bound& b, std::int64_t at, double times) {
    Fp32Bound r{b.terms, b.ulps, rows(b.magnitude, at, per)};
    for (double& v : r.magnitude.v) v *= times;
    return r;
  };
  // The reference on the whole batch. Each rank's dy is d(its mean loss)/dy: with the loss the
  // mean over ranks, that is `ranks` times the whole batch's, and so are its dx and dbeta.
  const auto f = ref::batch_norm_train(x, nullptr, beta, eps);
  const auto g = ref::batch_norm_backward_train(x, nullptr, f, dy);
  ref::batch_norm_update_running(rm, rv, f, momentum, whole[0] * whole[2] * whole[3]);

  std::vector<std::vector<float>> dbeta(ranks);
  ThreadGroup group(ranks);
  group.run([&](ThreadGroup::Rank& rank) {
    Context rc(ContextOptions{.poison_new_tensors = true});
    const std::int64_t at = rank.rank() * per;
    ops::BatchNormArgs args{Tensor(),
                            upload(rc, beta),
                            upload(rc, rm0),
                            upload(rc, rv0),
                            static_cast<float>(momentum),
                            static_cast<float>(eps),
                            &rank};
    const Tensor xs = upload(rc, rows(x, at, per));
    Tensor y = Tensor::empty(rc, xs.shape());
    y.poison();
    const auto saved = ops::batch_norm_train(xs, args, y);
    Tensor dx = Tensor::empty(rc, xs.shape()), db = Tensor::empty(rc, {c});
    dx.poison();
    db.poison();
    ref::Array dys = rows(dy, at, per);
    for (auto& v : dys.v) v *= ranks;
    ops::batch_norm_backward(xs, upload(rc, dys), args, saved, true, {dx}, {Tensor()}, {db});
    EXPECT_EQ(rank.calls, 3) << "two reductions in the forward, one in the backward";
    SCOPED_TRACE(testing::Message() << "rank " << rank.rank());
    EXPECT_FP32(y, rows(f.y, at, per), part(bounds.y, at, 1));
    EXPECT_FP32(saved.mean, f.mean, bounds.mean);
    EXPECT_FP32(saved.invstd, f.invstd, bounds.invstd);
    EXPECT_FP32(args.running_mean, rm, bounds.running_mean);
    EXPECT_FP32(args.running_var, rv, bounds.running_var);
    ref::Array dx_whole = rows(g.dx, at, per);
    for (auto& v : dx_whole.v) v *= ranks;
    EXPECT_FP32(dx, dx_whole, part(bounds.dx, at, ranks));
    dbeta[static_cast<std::size_t>(rank.rank())] = db.download();
  });
  // Each rank's dbeta is its own part; their mean (what the gradient averaging takes) is the whole's.
  std::vector<float> mean(static_cast<std::size_t>(c), 0.0f);
  for (const auto& d : dbeta)
    for (std::size_t i = 0; i < mean.size(); ++i) mean[i] += d[i] / ranks;
  EXPECT_FP32(mean, g.dbeta, (Fp32Bound{bounds.dbeta.terms + ranks + 2, fp32::kDivide, bounds.dbeta.magnitude}));
}

TEST(GradientAverager, EveryRankGetsTheMeanOfTheRanksGradients) {
  const int ranks = 3;
  std::vector<std::vector<float>> a(ranks), b(ranks);
  for (int r = 0; r < ranks; ++r) a[r] = random_values(7), b[r] = random_values(300);
  ThreadGroup group(ranks);
  group.run([&](ThreadGroup::Rank& rank) {
    Context rc(ContextOptions{.poison_new_tensors = true});
    const std::size_t r = static_cast<std::size_t>(rank.rank());
    Var pa = make_var(Tensor::zeros(rc, {7}), true), pb = make_var(Tensor::zeros(rc, {3, 100}), true);
    Var none = make_var(Tensor::zeros(rc, {5}), true);  // no gradient in this pass: left alone
    pa->grad = Tensor::from(rc, {7}, a[r]);
    pb->grad = Tensor::from(rc, {3, 100}, b[r]);
    pa->has_grad = pb->has_grad = true;
    GradientAverager avg(rank, {{pa}, {none}, {pb}}, 64);  // buckets of 64: several messages
    avg.average();
    EXPECT_EQ(avg.floats(), 7 + 5 + 300);
    EXPECT_EQ(rank.calls, 1 + 5) << "the arrival, then 312 floats in buckets of 64";
    EXPECT_FALSE(none->has_grad);
    const auto ga = pa->grad.download(), gb = pb->grad.download();
    for (std::size_t i = 0; i < ga.size(); ++i) EXPECT_NEAR(ga[i], (a[0][i] + a[1][i] + a[2][i]) / 3, 1e-6) << i;
    for (std::size_t i = 0; i < gb.size(); ++i) EXPECT_NEAR(gb[i], (b[0][i] + b[1][i] + b[2][i]) / 3, 1e-6) << i;
  });
}

// Ranks on a node with several GPUs take them round robin by local rank; the CPU driver beside
// them is never the default while a GPU is there; without GPUs, all share the first device; an
// explicit selector still wins.
TEST(DeviceChoice, LocalRanksTakeTheGpusRoundRobin) {
  auto device = [](std::uint32_t i, const char* name, bool discrete) {
    DeviceInfo d;
    d.index = i;
    d.name = name;
    d.discrete = discrete;
    d.supported = true;
    return d;
  };
  // The default path is under test: a $KEYPOSE_DEVICE of the test run is set aside meanwhile.
  const char* env = std::getenv("KEYPOSE_DEVICE");
  const std::string saved = env ? env : "";
  unsetenv("KEYPOSE_DEVICE");
  const std::vector<DeviceInfo> node{device(0, "llvmpipe", false), device(1, "NVIDIA H100 a", true),
                                     device(2, "NVIDIA H100 b", true)};
  EXPECT_EQ(choose_device(node, "", 0).index, 1u);
  EXPECT_EQ(choose_device(node, "", 1).index, 2u);
  EXPECT_EQ(choose_device(node, "", 2).index, 1u);
  EXPECT_EQ(choose_device(node, "0", 1).index, 0u);
  const std::vector<DeviceInfo> laptop{device(0, "llvmpipe", false)};
  EXPECT_EQ(choose_device(laptop, "", 3).index, 0u);
  if (env) setenv("KEYPOSE_DEVICE", saved.c_str(), 1);
}

}  // namespace
}  // namespace kp::test
