#include "engine/ops/batchnorm.h"

#include "engine/collective.h"
#include "engine/ops/reduce.h"

namespace kp::ops {

namespace {

enum NormMode : std::int32_t { kNormalize = 0, kBackwardBatch = 1, kBackwardRunning = 2, kInputFromOutput = 3 };
enum StatsMode : std::int32_t { kMean = 0, kFinalize = 1, kEval = 2, kGrads = 3, kFold = 4, kMerge = 5 };

struct NormPush {
  std::uint64_t x, dy, o, mean, invstd, gamma, beta, sums;
  std::uint32_t rows, hw, channels;
  float count, slope;
};

struct SumsPush {
  std::uint64_t x, dy, o, mean, invstd, gamma, beta;
  std::uint32_t rows, hw, channels;
  float slope;
};

enum SumsMode : std::int32_t { kSumX = 0, kSumSquares = 1, kSumGrads = 2, kSumGradsActivated = 3, kMoments = 4 };

// Both batch-norm shaders run one workgroup per (n, c) plane; pairs need even planes and 8-byte
// aligned tensors (views may start anywhere).
bool plane_pairs_fit(std::int64_t hw, std::initializer_list<const Tensor*> ts) {
  if (hw % 2 != 0) return false;
  for (const Tensor* t : ts)
    if (t && t->defined() && !aligned8(*t)) return false;
  return true;
}

const Kernel& plane_kernel(Context& ctx, const char* shader, std::int64_t hw, const char* op,
                           std::initializer_list<std::int32_t> spec) {
  const std::string name = std::string(shader) + (ctx.info().int64 ? "_wide" : "");
  return ctx.kernel(name, {row_local_size(op, ctx, hw, 1), 1, 1}, spec);
}

// Per-plane sums of x (and dy) into [N, C] (one sum) or [N, 2, C] (two), then over n into out;
// kMoments: the per-plane moments [N, 2, C] themselves, returned (batchnorm_stats merges them).
Tensor channel_sums(SumsMode mode, const Tensor& x, const Tensor& dy, const BatchNormArgs& a, const BatchNormSaved& s,
                    float slope, const Tensor& out, const char* op) {
  Context& ctx = x.ctx();
  const std::int64_t n = x.dim(0), c = x.dim(1), hw = x.dim(2) * x.dim(3);
  const bool two = mode >= kSumGrads, uses_dy = mode == kSumGrads || mode == kSumGradsActivated;
  Tensor per_plane = Tensor::empty(ctx, {n, two ? 2 * c : c});
  const bool act = mode == kSumGradsActivated;
  SumsPush p{addr(x),
             uses_dy ? addr(dy) : 0,
             addr(per_plane),
             mode == kSumSquares || mode == kSumGrads ? addr(s.mean) : 0,
             act ? addr(s.invstd) : 0,
             act ? addr(a.gamma) : 0,
             act ? addr(a.beta) : 0,
             u32(op, n * c),
             u32(op, hw),
             u32(op, c),
             slope};
  Accesses acc;
  acc.read(x).write(per_plane);
  if (uses_dy) acc.read(dy);
  if (mode == kSumSquares || mode == kSumGrads) acc.read(s.mean);
  if (act) acc.read(s.invstd).read(a.gamma).read(a.beta);
  const bool pairs = plane_pairs_fit(hw, {&x, uses_dy ? &dy : nullptr});
  launch(ctx, plane_kernel(ctx, "batchnorm_sums", hw, op, {mode, act && a.gamma.defined() ? 1 : 0, pairs ? 1 : 0}), p,
         ctx.grid(static_cast<std::uint64_t>(n * c)), acc, "batch_norm_sums");
  if (mode == kMoments) return per_plane;
  reduce_leading(per_plane, 1.0f, {out});
  return {};
}

struct StatsPush {
  std::uint64_t sums, mean, invstd, running_mean, running_var, dgamma, dbeta;
  std::uint32_t channels;
  float count, eps, momentum;
  std::uint32_t update_running, has_gamma, accumulate, accumulate_gamma;
  std::uint32_t planes;
};

void check(const char* op, const Tensor& x, const BatchNormArgs& a, const Tensor& y) {
  common_context(op, {{"x", &x},
                      {"gamma", &a.gamma},
                      {"beta", &a.beta},
                      {"running_mean", &a.running_mean},
                      {"running_var", &a.running_var},
                      {"y", &y}});
  require_rank(op, "x", x, 4);
  const Shape c{x.dim(1)};
  if (a.gamma.defined()) require_shape(op, "gamma", a.gamma, c);
  require_shape(op, "beta", a.beta, c);
  require_shape(op, "running_mean", a.running_mean, c);
  require_shape(op, "running_var", a.running_var, c);
  if (y.defined()) require_shape(op, "y", y, x.shape());
  KP_REQUIRE(a.eps >= 0 && a.momentum >= 0 && a.momentum <= 1, op, ": eps ", a.eps, " and momentum ", a.momentum,
             " must satisfy eps >= 0, 0 <= momentum <= 1");
}

void stats(Context& ctx, StatsMode mode, const Tensor& sums, const BatchNormSaved& s, const BatchNormArgs& a,
           float count, bool update_running, const Out& dgamma, const Out& dbeta, std::uint32_t planes = 0) {
  const std::int64_t c = s.mean.numel();
  // Each mode pushes the addresses it uses and declares exactly those (the race check holds the
  // two to each other); the others stay 0.
  Accesses acc;
  acc.read(sums);
  StatsPush p{addr(sums),
              0,
              0,
              0,
              0,
              0,
              0,
              static_cast<std::uint32_t>(c),
              count,
              a.eps,
              a.momentum,
              update_running,
              dgamma.t.defined(),
              dbeta.accumulate,
              dgamma.accumulate,
              planes};
  const bool running = (mode == kFinalize || mode == kMerge) && update_running;
  switch (mode) {
    case kMean:
      acc.write(s.mean);
      break;
    case kFinalize:
    case kMerge:
      if (mode == kFinalize) acc.read(s.mean);
      if (mode == kMerge) acc.write(s.mean);
      acc.write(s.invstd);
      if (running) acc.write(a.running_mean).write(a.running_var);
      break;
    case kEval:
      acc.read(a.running_mean).read(a.running_var).write(s.mean).write(s.invstd);
      break;
    case kGrads:
      acc.read(s.invstd).write(dgamma.t).write(dbeta.t);
      break;
    case kFold:
      KP_REQUIRE(false, "batch_norm_stats: fold runs through batch_norm_fold");
      break;
  }
  if (mode != kGrads) p.mean = addr(s.mean);
  if (mode != kMean) p.invstd = addr(s.invstd);
  if (running || mode == kEval) {
    p.running_mean = addr(a.running_mean);
    p.running_var = addr(a.running_var);
  }
  if (mode == kGrads) {
    p.dgamma = addr(dgamma.t);
    p.dbeta = addr(dbeta.t);
  }
  if (mode == kGrads && dbeta.accumulate) acc.read(dbeta.t);
  if (mode == kGrads && dgamma.accumulate) acc.read(dgamma.t);
  launch_1d(ctx, "batchnorm_stats", {mode}, p, c, acc, "batch_norm_stats");
}

void check_slope(const char* op, std::optional<float> slope) {
  KP_REQUIRE(!slope || *slope > 0, op, ": leaky ReLU slope ", slope.value_or(0),
             " must be positive (the backward inverts the activation)");
}

// One elementwise pass of shaders/batchnorm.glsl over the planes of `in` into out.
void plane_pass(NormMode mode, const Tensor& in, const Tensor& dy, const BatchNormArgs& a, const BatchNormSaved& s,
                const Tensor& sums, const Out& out, std::optional<float> slope, const char* op, float count = 0) {
  Context& ctx = in.ctx();
  const std::int64_t n = in.dim(0), c = in.dim(1), hw = in.dim(2) * in.dim(3);
  if (count == 0) count = static_cast<float>(n * hw);
  NormPush p{addr(in),   addr(dy),       addr(out.t), addr(s.mean), addr(s.invstd), addr(a.gamma),       addr(a.beta),
             addr(sums), u32(op, n * c), u32(op, hw), u32(op, c),   count,          slope.value_or(1.0f)};
  Accesses acc;
  acc.read(in).read(dy).read(s.mean).read(s.invstd).read(a.gamma).read(a.beta).read(sums).write(out.t);
  if (out.accumulate) acc.read(out.t);
  const bool pairs = plane_pairs_fit(hw, {&in, &dy, &out.t});
  launch(ctx,
         plane_kernel(ctx, "batchnorm", hw, op,
                      {mode, a.gamma.defined() ? 1 : 0, slope ? 1 : 0, pairs ? 1 : 0, out.accumulate ? 1 : 0}),
         p, ctx.grid(static_cast<std::uint64_t>(n * c)), acc, op);
}

// MODE 0 (normalize, y from x) or MODE 3 (x from y): elementwise with per-channel statistics.
void elementwise(NormMode mode, const Tensor& in, const BatchNormArgs& a, const BatchNormSaved& s, const Tensor& out,
                 std::optional<float> slope, const char* op) {
  plane_pass(mode, in, Tensor(), a, s, Tensor(), {out}, slope, op);
}

// Synchronized batch norm: the per-channel sums and the element count summed over the ranks (a
// host round trip); returns the count of the whole batch. Without a group, the local count.
float synced(const BatchNormArgs& a, const Tensor& sums, float count) {
  if (!a.sync || a.sync->size() == 1) return count;
  float c[1] = {count};
  allreduce_sum(*a.sync, sums, c);
  return c[0];
}

void normalize(const Tensor& x, const BatchNormArgs& a, const BatchNormSaved& s, const Tensor& y,
               std::optional<float> slope = std::nullopt) {
  elementwise(kNormalize, x, a, s, y, slope, "batch_norm");
}

}  // namespace

BatchNormSaved batch_norm_train(const Tensor& x, const BatchNormArgs& a, const Tensor& y, bool update_running,
                                std::optional<float> slope) {
  check("batch_norm_train", x, a, y);
  check_slope("batch_norm_train", slope);
  Context& ctx = x.ctx();
  const std::int64_t c = x.dim(1);
  const float local = static_cast<float>(x.dim(0) * x.dim(2) * x.dim(3));
  KP_REQUIRE(local > 0, "batch_norm_train: x of shape ", x.shape().str(), " has no elements per channel");
  BatchNormSaved s{Tensor::empty(ctx, {c}), Tensor::empty(ctx, {c})};
  if (!a.sync || a.sync->size() == 1) {
    // One pass: each plane's mean and squared deviations, merged per channel.
    const Tensor moments = channel_sums(kMoments, x, {}, a, s, 1.0f, {}, "batch_norm_train");
    stats(ctx, kMerge, moments, s, a, local, update_running, {}, {}, u32("batch_norm_train", x.dim(0)));
    normalize(x, a, s, y, slope);
    return s;
  }
  // Across ranks, two passes (mean, then squared deviations): stable where E[x^2] - E[x]^2 is not.
  Tensor sums = Tensor::empty(ctx, {c});
  channel_sums(kSumX, x, {}, a, s, 1.0f, sums, "batch_norm_train");
  const float count = synced(a, sums, local);
  stats(ctx, kMean, sums, s, a, count, false, {}, {});
  Tensor sq = Tensor::empty(ctx, {c});
  channel_sums(kSumSquares, x, {}, a, s, 1.0f, sq, "batch_norm_train");
  synced(a, sq, local);
  stats(ctx, kFinalize, sq, s, a, count, update_running, {}, {});
  normalize(x, a, s, y, slope);
  return s;
}

BatchNormSaved batch_norm_eval(const Tensor& x, const BatchNormArgs& a, const Tensor& y, std::optional<float> slope) {
  check("batch_norm_eval", x, a, y);
  check_slope("batch_norm_eval", slope);
  Context& ctx = x.ctx();
  const std::int64_t c = x.dim(1);
  BatchNormSaved s{Tensor::empty(ctx, {c}), Tensor::empty(ctx, {c})};
  stats(ctx, kEval, a.running_mean, s, a, 1.0f, false, {}, {});
  normalize(x, a, s, y, slope);
  return s;
}

Tensor batch_norm_input_from_output(const Tensor& y, const BatchNormArgs& a, const BatchNormSaved& s,
                                    std::optional<float> slope) {
  const char* op = "batch_norm_input_from_output";
  check(op, y, a, Tensor());
  check_slope(op, slope);
  common_context(op, {{"y", &y}, {"mean", &s.mean}, {"invstd", &s.invstd}});
  require_shape(op, "mean", s.mean, {y.dim(1)});
  require_shape(op, "invstd", s.invstd, {y.dim(1)});
  Tensor x = Tensor::empty(y.ctx(), y.shape());
  elementwise(kInputFromOutput, y, a, s, x, slope, op);
  return x;
}

namespace {

// The backward of bn(x) (from x) or of leaky(bn(x)) (from its output y, with slope): two
// per-channel sums in one pass, then dx in another.
void backward(const char* op, const Tensor& in, const Tensor& dy, const BatchNormArgs& a, const BatchNormSaved& s,
              bool training, std::optional<float> slope, const Out& dx, const Out& dgamma, const Out& dbeta) {
  check(op, in, a, Tensor());
  common_context(op, {{"x", &in},
                      {"dy", &dy},
                      {"dx", &dx.t},
                      {"dgamma", &dgamma.t},
                      {"dbeta", &dbeta.t},
                      {"mean", &s.mean},
                      {"invstd", &s.invstd}});
  require_shape(op, "dy", dy, in.shape());
  if (dx.t.defined()) require_shape(op, "dx", dx.t, in.shape());
  Context& ctx = in.ctx();
  const std::int64_t c = in.dim(1);
  const bool need_sums =
      training ? dx.t.defined() || dgamma.t.defined() || dbeta.t.defined() : dgamma.t.defined() || dbeta.t.defined();
  Tensor sums;  // [2, C]: sum dy, sum dy*(x - mean)
  if (need_sums) {
    sums = Tensor::empty(ctx, {2, c});
    channel_sums(slope ? kSumGradsActivated : kSumGrads, in, dy, a, s, slope.value_or(1.0f), sums, op);
  }
  if (dgamma.t.defined() || dbeta.t.defined()) {
    KP_REQUIRE(dbeta.t.defined(), op, ": dgamma is computed together with dbeta; pass both");
    if (dgamma.t.defined()) {
      require_shape(op, "dgamma", dgamma.t, {c});
      KP_REQUIRE(a.gamma.defined(), op, ": dgamma asked for a batch norm without gamma");
    }
    require_shape(op, "dbeta", dbeta.t, {c});
    // From this rank's sums: the ranks' parameter gradients are averaged later, like the others.
    stats(ctx, kGrads, sums, s, a, 1.0f, false, dgamma, dbeta);
  }
  if (dx.t.defined()) {
    // Through the statistics of the whole batch: dx needs the sums over all ranks.
    const float count = training ? synced(a, sums, static_cast<float>(in.dim(0) * in.dim(2) * in.dim(3))) : 0.0f;
    plane_pass(training ? kBackwardBatch : kBackwardRunning, in, dy, a, s, sums, dx, slope, op, count);
  }
}

}  // namespace

void batch_norm_backward(const Tensor& x, const Tensor& dy, const BatchNormArgs& a, const BatchNormSaved& s,
                         bool training, const Out& dx, const Out& dgamma, const Out& dbeta) {
  backward("batch_norm_backward", x, dy, a, s, training, std::nullopt, dx, dgamma, dbeta);
}

void batch_norm_leaky_relu_backward(const Tensor& y, const Tensor& dy, const BatchNormArgs& a, const BatchNormSaved& s,
                                    bool training, float slope, const Out& dx, const Out& dgamma, const Out& dbeta) {
  check_slope("batch_norm_leaky_relu_backward", slope);
  backward("batch_norm_leaky_relu_backward", y, dy, a, s, training, slope, dx, dgamma, dbeta);
}

FoldedBatchNorm batch_norm_fold(const BatchNormArgs& a) {
  const char* op = "batch_norm_fold";
  Context& ctx = common_context(
      op, {{"beta", &a.beta}, {"gamma", &a.gamma}, {"running_mean", &a.running_mean}, {"running_var", &a.running_var}});
  require_rank(op, "beta", a.beta, 1);
  const Shape c{a.beta.dim(0)};
  if (a.gamma.defined()) require_shape(op, "gamma", a.gamma, c);
  require_shape(op, "running_mean", a.running_mean, c);
  require_shape(op, "running_var", a.running_var, c);
  FoldedBatchNorm f{Tensor::empty(ctx, c), Tensor::empty(ctx, c)};
  // MODE 4 reads gamma and beta through the dgamma/dbeta slots and writes scale, shift into invstd, mean.
  StatsPush p{0,
              addr(f.shift),
              addr(f.scale),
              addr(a.running_mean),
              addr(a.running_var),
              addr(a.gamma),
              addr(a.beta),
              u32(op, c[0]),
              1.0f,
              a.eps,
              a.momentum,
              0,
              a.gamma.defined(),
              0,
              0};
  Accesses acc;
  acc.read(a.gamma).read(a.beta).read(a.running_mean).read(a.running_var).write(f.scale).write(f.shift);
  launch_1d(ctx, "batchnorm_stats", {kFold}, p, c[0], acc, op);
  return f;
}

Tensor channel_affine(const Tensor& x, const Tensor& scale, const Tensor& shift) {
  const char* op = "channel_affine";
  common_context(op, {{"x", &x}, {"scale", &scale}, {"shift", &shift}});
  require_rank(op, "x", x, 4);
  require_shape(op, "scale", scale, {x.dim(1)});
  require_shape(op, "shift", shift, {x.dim(1)});
  Context& ctx = x.ctx();
  Tensor y = Tensor::empty(ctx, x.shape());
  const BatchNormSaved s{Tensor::zeros(ctx, {x.dim(1)}), scale};
  normalize(x, {Tensor(), shift, {}, {}}, s, y);
  return y;
}

void channel_affine_backward(const Tensor& dy, const Tensor& scale, const Out& dx) {
  const char* op = "channel_affine_backward";
  common_context(op, {{"dy", &dy}, {"scale", &scale}, {"dx", &dx.t}});
  require_rank(op, "dy", dy, 4);
  require_shape(op, "scale", scale, {dy.dim(1)});
  require_shape(op, "dx", dx.t, dy.shape());
  const BatchNormSaved saved{Tensor(), scale};
  plane_pass(kBackwardRunning, dy, dy, {}, saved, Tensor(), dx, std::nullopt, op);
}

}  // namespace kp::ops
