#include "engine/ops/conv2d_tune.h"

#include <algorithm>
#include <random>

#include "engine/ops/reduce.h"

namespace kp::ops {

std::string conv2d_forward_key(std::int64_t n, std::int64_t cin, std::int64_t cout, std::int64_t h, std::int64_t w,
                               int k, int d, bool fused) {
  return detail::concat("conv2d", fused ? "_fused" : "", " n", n, " ci", cin, " co", cout, " ", h, "x", w, " k", k,
                        " d", d);
}

std::string conv2d_weight_key(std::int64_t n, std::int64_t cin, std::int64_t cout, std::int64_t h, std::int64_t w,
                              int k, int d) {
  return detail::concat("conv2d_bwd_weight n", n, " ci", cin, " co", cout, " ", h, "x", w, " k", k, " d", d);
}

namespace {

Tensor random(Context& ctx, const Shape& s) {
  std::mt19937 rng(1);
  std::normal_distribution<float> d;
  std::vector<float> v(static_cast<std::size_t>(s.numel()));
  for (auto& x : v) x = d(rng);
  return Tensor::from(ctx, s, v);
}

// Device time of everything `record` submits (packing, kernel, reduction): best of 2 after a
// warm-up, so that a variant's extra passes count against it.
template <class F>
double time_op(Context& ctx, F record) {
  double best = 1e30;
  for (int r = 0; r < 3; ++r) {
    ctx.flush();
    record();
    ctx.flush();
    if (r > 0) best = std::min(best, ctx.stream().last_device_ms());
  }
  return best;
}

std::vector<ConvForwardConfig> forward_candidates(const DeviceInfo& d, std::int64_t cout, int k) {
  std::vector<ConvForwardConfig> c;
  if (conv2d_uses_subgroups(d)) {
    const int sg = static_cast<int>(d.subgroup_size);
    // Two columns per invocation in workgroups of 16 (nx 2, lx 16) and up to 384 accumulators:
    // they live in memory on a CPU either way, and more of them per load pays (BENCHMARKS.md).
    // A cob that does not divide cout wastes lanes, so cout itself (rounded up to the subgroup,
    // at most 64), 32 and 16; and the one-column kernel as a fallback.
    std::vector<int> cobs;
    for (std::int64_t cob : {std::min<std::int64_t>((cout + sg - 1) / sg * sg, 64), std::int64_t{32}, std::int64_t{16}})
      if (cob % sg == 0 && (cob <= cout || cobs.empty()) && std::find(cobs.begin(), cobs.end(), cob) == cobs.end())
        cobs.push_back(static_cast<int>(cob));
    for (int cob : cobs)
      for (int pb : {1, 2, 3, 4})
        if (cob * pb * 2 <= 384 && (pb > 1 || cob >= 32)) c.push_back({cob, pb, 16, sg, 0, 2});
    if (cout >= 32) c.push_back({32, 4, 64, sg, 0, 1});
  } else {
    for (int nx : {1, 2})
      for (int cob : {4, 8, 16, 32})
        for (int pb : {1, 2, 4, 8})
          for (int lx : {32, 64, 128})
            if (cob * pb * nx <= 128) c.push_back({cob, pb, lx, 0, 0, nx});
    // Tiles spaced by the dilation share input loads between taps (shaders/conv2d_tile.comp);
    // not offered on CPU devices, where lavapipe's compiler makes them slower.
    for (int cob : {8, 16})
      for (auto [pb, px] : {std::pair{2, 2}, {4, 2}, {2, 4}})
        for (int lx : {64, 128}) c.push_back({cob, pb, lx, 0, px});
    // Winograd F(4x4, 3x3): 4x fewer multiplies, 36 accumulators per output channel, so few
    // channels per invocation. Not offered on CPU devices: on lavapipe its loads cost what the
    // multiplies save (16 -> 16 channels: 14.2 against 12.6 ms; 48 -> 48: 57 against 60 ms;
    // BENCHMARKS.md) and each variant takes seconds to compile.
    if (k == 3)
      for (int cob : {4, 8})
        for (int lx : {32, 64, 128}) c.push_back({cob, 1, lx, 0, 0, 1, 4});
  }
  return c;
}

}  // namespace

std::vector<TuneResult> tune_conv2d(Context& ctx, const Shape& xs, const Shape& ws, int d, bool fused, bool backward) {
  std::vector<TuneResult> out;
  const std::int64_t n = xs[0], cin = xs[1], h = xs[2], wd = xs[3], cout = ws[0];
  const int k = static_cast<int>(ws[2]);
  const bool was = ctx.stream().profiling();
  ctx.flush();
  ctx.stream().set_profiling(true);
  // Forward, and backward data as the forward of Cout -> Cin.
  for (int pass = 0; pass < (backward ? 2 : 1); ++pass) {
    const std::int64_t ci = pass ? cout : cin, co = pass ? cin : cout;
    const bool f = fused && pass == 0;
    const std::string key = conv2d_forward_key(n, ci, co, h, wd, k, d, f);
    if (ctx.tuning().get(key)) continue;
    const Tensor x = random(ctx, {n, ci, h, wd}), w = random(ctx, {co, ci, k, k});
    const Tensor y = Tensor::empty(ctx, {n, co, h, wd});
    const ConvEpilogue epi{random(ctx, {co}), random(ctx, {co}), 0.1f};
    TuneResult r{key, 1e30, 0, {}};
    auto run = [&](const ConvForwardConfig& cfg) {
      return time_op(ctx, [&] {
        if (f)
          conv2d_fused(x, w, {}, d, epi, cfg);
        else
          conv2d_forward(x, w, {}, d, {y}, cfg);
      });
    };
    const ConvForwardConfig def = conv2d_defaults(ctx.info(), ConvForwardConfig{});
    r.default_ms = run(ConvForwardConfig{});
    r.best_ms = r.default_ms;
    r.choice = {def.cob, def.pb, def.lx, def.sg, def.px, def.nx, def.wino};
    for (const auto& cfg : forward_candidates(ctx.info(), co, k)) {
      const double ms = run(cfg);
      if (ms < r.best_ms) {
        r.best_ms = ms;
        r.choice = {cfg.cob, cfg.pb, cfg.lx, cfg.sg, cfg.px, cfg.nx, cfg.wino};
      }
    }
    ctx.tuning().put(key, r.choice);
    out.push_back(r);
  }
  if (backward) {
    const std::string key = conv2d_weight_key(n, cin, cout, h, wd, k, d);
    if (!ctx.tuning().get(key)) {
      const Tensor x = random(ctx, xs), dy = random(ctx, {n, cout, h, wd}), dw = Tensor::empty(ctx, ws);
      TuneResult r{key, 1e30, 0, {}};
      auto run = [&](const ConvWeightConfig& cfg) {
        return time_op(ctx, [&] { conv2d_backward_weight(x, dy, d, {dw}, cfg); });
      };
      const ConvWeightConfig def = conv2d_defaults(ctx.info(), ConvWeightConfig{0, -1});
      r.default_ms = run(ConvWeightConfig{});
      r.best_ms = r.default_ms;
      r.choice = {def.cob, def.sg};
      const bool cpu = def.sg > 0;
      for (int cob : cpu ? std::vector<int>{16, 24, 32, 48} : std::vector<int>{4, 8, 16}) {
        const double ms = run({cob, def.sg});
        if (ms < r.best_ms) {
          r.best_ms = ms;
          r.choice = {cob, def.sg};
        }
      }
      ctx.tuning().put(key, r.choice);
      out.push_back(r);
    }
  }
  ctx.stream().set_profiling(was);
  return out;
}

}  // namespace kp::ops
