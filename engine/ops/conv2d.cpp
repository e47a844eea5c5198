#include "engine/ops/conv2d.h"

#include <algorithm>

#include "engine/ops/conv2d_tune.h"
#include "engine/ops/reduce.h"

namespace kp::ops {

namespace {

struct PackPush {
  std::uint64_t w, packed;
  std::uint32_t cout, cin, kk, out_pad;
};

struct WinogradPackPush {
  std::uint64_t w, packed;
  std::uint32_t cout, cin, out_pad;
};

struct ForwardPush {
  std::uint64_t x, w4, w1, bias, y, scale, shift;
  std::uint32_t n, cin, cout, h, width;
  std::int32_t dilation;
  std::uint32_t cout_pad, has_bias, accumulate;
  float slope;
};

struct WeightPush {
  std::uint64_t x, dy, part;
  std::uint32_t n, cin, cout, h, width;
  std::int32_t dilation;
  std::uint32_t pixels_per_chunk, pixel_begin, pixel_end;
};

std::int64_t round_up(std::int64_t v, std::int64_t m) { return (v + m - 1) / m * m; }

// Validates w [Cout, Cin, K, K] against an input with `cin` channels; returns K.
int check_weights(const char* op, const Tensor& w, std::int64_t cin, const Tensor& x, const char* xname, int dilation) {
  require_rank(op, "w", w, 4);
  const std::int64_t k = w.dim(2);
  KP_REQUIRE(w.dim(3) == k && (k == 1 || k == 3), op, ": w has shape ", w.shape().str(),
             "; supported kernels are [Cout, Cin, 3, 3] and [Cout, Cin, 1, 1]");
  KP_REQUIRE(w.dim(1) == cin, op, ": w ", w.shape().str(), " expects ", w.dim(1), " input channels but ", xname, " ",
             x.shape().str(), " has ", cin, "; w must be [Cout, Cin, K, K] with Cin = C of ", xname);
  KP_REQUIRE(dilation >= 1, op, ": dilation must be >= 1, got ", dilation);
  KP_REQUIRE(std::max(w.dim(0), cin) * k * k <= kMaxLoopTrips, op, ": ", std::max(w.dim(0), cin),
             " channels exceed the kernels' limit of ", kMaxLoopTrips / (k * k), " for ", k, "x", k, " convolutions");
  return static_cast<int>(k);
}

void check_config(const char* op, const ConvForwardConfig& c) {
  KP_REQUIRE(c.cob >= 4 && c.cob % 4 == 0 && c.cob <= 128 && c.pb >= 1 && c.pb <= 16 && c.lx >= 1 && c.lx <= 1024 &&
                 c.sg >= 0 && (c.sg == 0 || (c.cob % c.sg == 0 && c.lx % c.sg == 0)) && c.px >= 0 && c.px <= 8 &&
                 (c.nx == 1 || (c.nx == 2 && c.px == 0)),
             op, ": bad kernel config cob=", c.cob, " pb=", c.pb, " lx=", c.lx, " sg=", c.sg, " px=", c.px,
             " nx=", c.nx,
             " (cob a multiple of 4 up to 128, pb 1-16, lx 1-1024, cob and lx multiples of sg, px 0-8, nx 1 or 2 and"
             " 2 only without px)");
  KP_REQUIRE(c.wino == 0 || (c.wino == 4 && c.px == 0 && c.cob <= 64), op, ": bad kernel config wino=", c.wino,
             " cob=", c.cob, " (wino is 0 or 4, and 4 takes cob up to 64 and no px)");
}

// 64-bit pairs (the *_wide kernels) along a row: the device has shaderInt64 and every pair a tap
// reads starts at an even column of an even-width row (column offsets even: 1x1 or even dilation).
bool pairs_fit(const DeviceInfo& d, std::int64_t width, int k, int dilation) {
  return d.int64 && width % 2 == 0 && (k == 1 || dilation % 2 == 0);
}

// The forward kernels' (direct and Winograd) push constants and memory accesses.
std::pair<ForwardPush, Accesses> forward_launch(const char* op, const Tensor& in, const Tensor& packed,
                                                const Tensor& bias, int dilation, std::int64_t pad, const Out& out,
                                                const ConvEpilogue* epi) {
  ForwardPush fp{addr(in),
                 addr(packed),
                 addr(packed),
                 addr(bias),
                 addr(out.t),
                 epi ? addr(epi->scale) : 0,
                 epi ? addr(epi->shift) : 0,
                 u32(op, in.dim(0)),
                 u32(op, in.dim(1)),
                 u32(op, out.t.dim(1)),
                 u32(op, in.dim(2)),
                 u32(op, in.dim(3)),
                 dilation,
                 u32(op, pad),
                 bias.defined(),
                 out.accumulate,
                 epi ? epi->slope : 0.0f};
  Accesses fa;
  fa.read(in).read(packed).read(bias).write(out.t);
  if (epi) fa.read(epi->scale).read(epi->shift);
  if (out.accumulate) fa.read(out.t);
  return {fp, fa};
}

// The Winograd F(4x4, 3x3) path of run_forward: weights transformed (and, for backward data,
// transposed and flipped) into [cin, 36, pad], then conv2d_winograd over tiles of 4x4 outputs.
void run_winograd(const char* op, const Tensor& in, const Tensor& w, const Tensor& bias, int dilation, bool transpose,
                  const Out& out, const ConvForwardConfig& cfg, std::int64_t pad, const ConvEpilogue* epi) {
  Context& ctx = in.ctx();
  const std::int64_t n = in.dim(0), cin = in.dim(1), h = in.dim(2), wd = in.dim(3);
  Tensor packed = Tensor::empty(ctx, {cin * 36 * pad});
  WinogradPackPush pp{addr(w), addr(packed), u32(op, w.dim(0)), u32(op, w.dim(1)), u32(op, pad)};
  Accesses pa;
  pa.read(w).write(packed);
  launch_1d(ctx, "conv2d_winograd_pack", {transpose ? 1 : 0}, pp, cin * pad, pa, "conv2d_winograd_pack");

  const auto [fp, fa] = forward_launch(op, in, packed, bias, dilation, pad, out, epi);
  const bool wide = ctx.info().int64;
  const bool wide_w = wide && cfg.sg > 0 && (cfg.cob / cfg.sg) % 2 == 0 && aligned8(packed);
  const std::int64_t span = 4 * static_cast<std::int64_t>(dilation);
  const std::int64_t xslots = dilation * ((wd + span - 1) / span), yslots = dilation * ((h + span - 1) / span);
  const auto& kernel = ctx.kernel(wide ? "conv2d_winograd_wide" : "conv2d_winograd",
                                  {static_cast<std::uint32_t>(cfg.lx), 1, 1}, {cfg.cob, cfg.sg, epi ? 1 : 0, wide_w});
  launch(ctx, kernel, fp, {ceil_div(xslots, cfg.lx), u32(op, yslots), u32(op, n * (pad / cfg.cob))}, fa, op);
}

// Packs w for the forward kernel ("transpose" for backward data) and runs it: out (+)= conv(in).
void run_forward(const char* op, const Tensor& in, const Tensor& w, const Tensor& bias, int dilation, int k,
                 bool transpose, const Out& out, const ConvForwardConfig& requested,
                 const ConvEpilogue* epi = nullptr) {
  Context& ctx = in.ctx();
  const std::int64_t n = in.dim(0), cin = in.dim(1), h = in.dim(2), wd = in.dim(3);
  const std::int64_t cout = out.t.dim(1);
  const bool automatic = requested.cob == 0 && requested.pb == 0 && requested.lx == 0 && requested.sg < 0 &&
                         requested.px == 0 && requested.nx == 0;
  ConvForwardConfig cfg = conv2d_defaults(ctx.info(), requested);
  if (automatic) {
    const auto t = ctx.tuning().get(conv2d_forward_key(n, cin, cout, h, wd, k, dilation, epi != nullptr));
    if (t && t->size() >= 4 && t->size() <= 7)
      cfg = {(*t)[0],
             (*t)[1],
             (*t)[2],
             (*t)[3],
             t->size() >= 5 ? (*t)[4] : 0,
             t->size() >= 6 ? (*t)[5] : 1,
             t->size() == 7 ? (*t)[6] : 0};
  }
  if (k != 3) cfg.wino = 0;  // Winograd is for 3x3 kernels; a 1x1 layer runs direct
  // Few output channels: a smaller block wastes fewer lanes (16 -> 16 layers, heads).
  if (requested.cob == 0) {
    const int step = std::max(4, cfg.sg);
    cfg.cob = std::min<int>(cfg.cob, static_cast<int>(round_up(out.t.dim(1), step)));
  }
  check_config(op, cfg);
  const std::int64_t pad = round_up(cout, cfg.cob);
  if (cfg.wino == 4) {
    run_winograd(op, in, w, bias, dilation, transpose, out, cfg, pad, epi);
    return;
  }
  const std::int64_t kk = k * k;
  Tensor packed = Tensor::empty(ctx, {cin * kk * pad});
  PackPush pp{addr(w), addr(packed), u32(op, w.dim(0)), u32(op, w.dim(1)), u32(op, kk), u32(op, pad)};
  Accesses pa;
  pa.read(w).write(packed);
  launch_1d(ctx, "conv2d_pack", {transpose ? 1 : 0}, pp, packed.numel(), pa, "conv2d_pack");

  const auto [fp, fa] = forward_launch(op, in, packed, bias, dilation, pad, out, epi);
  const auto lx = static_cast<std::uint32_t>(cfg.lx);
  const std::uint32_t co_groups = u32(op, n * (pad / cfg.cob));
  if (cfg.px == 0) {
    // 64-bit pairs (conv2d_wide): inputs when every pair is 8-byte aligned (even width, even
    // column offsets, aligned base), weights when each lane's share is a whole number of pairs,
    // outputs when the width is even and the output aligned.
    const bool wide = ctx.info().int64;
    const bool wide_x = cfg.nx == 2 && pairs_fit(ctx.info(), wd, k, dilation) && aligned8(in);
    const bool wide_w = wide && cfg.sg > 0 && (cfg.cob / cfg.sg) % 2 == 0 && aligned8(packed);
    const bool wide_y = wide && cfg.nx == 2 && wd % 2 == 0 && aligned8(out.t);
    const auto& kernel = ctx.kernel(wide ? "conv2d_wide" : "conv2d", {lx, 1, 1},
                                    {k, cfg.cob, cfg.pb, cfg.sg, epi ? 1 : 0, cfg.nx, wide_x, wide_w, wide_y});
    launch(ctx, kernel, fp, {ceil_div(wd, cfg.lx * cfg.nx), ceil_div(h, cfg.pb), co_groups}, fa, op);
    return;
  }
  // Tile kernel: output positions grouped by residue modulo the dilation (shaders/conv2d_tile.comp).
  const std::int64_t xslots = dilation * ((wd + cfg.px * dilation - 1) / (cfg.px * dilation));
  const std::int64_t yslots = dilation * ((h + cfg.pb * dilation - 1) / (cfg.pb * dilation));
  const auto& kernel = ctx.kernel("conv2d_tile", {lx, 1, 1}, {k, cfg.cob, cfg.pb, cfg.sg, epi ? 1 : 0, cfg.px});
  launch(ctx, kernel, fp, {ceil_div(xslots, cfg.lx), u32(op, yslots), co_groups}, fa, op);
}

}  // namespace

bool conv2d_uses_subgroups(const DeviceInfo& d) {
  return d.type == "CPU" && d.subgroup_shuffle && d.subgroup_size >= 4;
}

ConvForwardConfig conv2d_defaults(const DeviceInfo& d, ConvForwardConfig c) {
  const bool sub = conv2d_uses_subgroups(d);
  if (c.sg < 0) c.sg = sub ? static_cast<int>(d.subgroup_size) : 0;
  // On a CPU device with 64-bit loads, 2 rows x 2 columns x 64 channels in workgroups of 16
  // (BENCHMARKS.md); else 4 rows x 1 column x 32 channels. Only when the blocking is not set by
  // hand, so that a hand-set pb or cob keeps its accumulator count.
  const bool pairs = sub && d.int64 && c.sg > 0 && c.pb == 0 && c.nx == 0 && c.px == 0;
  if (c.cob == 0) c.cob = c.sg > 0 ? std::max(pairs ? 64 : 32, c.sg) : 16;
  if (c.pb == 0) c.pb = pairs ? 2 : 4;
  if (c.lx == 0) c.lx = pairs ? 16 : 64;
  if (c.nx == 0) c.nx = pairs ? 2 : 1;
  return c;
}

ConvWeightConfig conv2d_defaults(const DeviceInfo& d, ConvWeightConfig c) {
  if (c.sg < 0) c.sg = conv2d_uses_subgroups(d) ? static_cast<int>(d.subgroup_size) : 0;
  if (c.cob == 0) c.cob = c.sg > 0 ? std::max(32, c.sg) : 8;
  return c;
}

double conv2d_flops(const Shape& x, const Shape& w) {
  return 2.0 * static_cast<double>(x[0]) * x[2] * x[3] * w[0] * w[1] * w[2] * w[3];
}

void conv2d_forward(const Tensor& x, const Tensor& w, const Tensor& bias, int dilation, const Out& y,
                    const ConvForwardConfig& cfg) {
  const char* op = "conv2d";
  common_context(op, {{"x", &x}, {"w", &w}, {"bias", &bias}, {"y", &y.t}});
  require_rank(op, "x", x, 4);
  const int k = check_weights(op, w, x.dim(1), x, "x", dilation);
  if (bias.defined()) require_shape(op, "bias", bias, {w.dim(0)});
  require_shape(op, "y", y.t, {x.dim(0), w.dim(0), x.dim(2), x.dim(3)});
  run_forward(op, x, w, bias, dilation, k, false, y, cfg);
}

Tensor conv2d_fused(const Tensor& x, const Tensor& w, const Tensor& bias, int dilation, const ConvEpilogue& epi,
                    const ConvForwardConfig& cfg) {
  const char* op = "conv2d_fused";
  common_context(op, {{"x", &x}, {"w", &w}, {"bias", &bias}, {"scale", &epi.scale}, {"shift", &epi.shift}});
  require_rank(op, "x", x, 4);
  const int k = check_weights(op, w, x.dim(1), x, "x", dilation);
  if (bias.defined()) require_shape(op, "bias", bias, {w.dim(0)});
  require_shape(op, "scale", epi.scale, {w.dim(0)});
  require_shape(op, "shift", epi.shift, {w.dim(0)});
  Tensor y = Tensor::empty(x.ctx(), {x.dim(0), w.dim(0), x.dim(2), x.dim(3)});
  run_forward(op, x, w, bias, dilation, k, false, {y}, cfg, &epi);
  return y;
}

Tensor conv2d(const Tensor& x, const Tensor& w, const Tensor& bias, int dilation) {
  require_rank("conv2d", "x", x, 4);
  require_rank("conv2d", "w", w, 4);
  Tensor y = Tensor::empty(x.ctx(), {x.dim(0), w.dim(0), x.dim(2), x.dim(3)});
  conv2d_forward(x, w, bias, dilation, {y});
  return y;
}

void conv2d_backward_data(const Tensor& dy, const Tensor& w, int dilation, const Out& dx,
                          const ConvForwardConfig& cfg) {
  const char* op = "conv2d_backward_data";
  common_context(op, {{"dy", &dy}, {"w", &w}, {"dx", &dx.t}});
  require_rank(op, "dy", dy, 4);
  require_rank(op, "dx", dx.t, 4);
  const int k = check_weights(op, w, dx.t.dim(1), dx.t, "dx", dilation);
  require_shape(op, "dy", dy, {dx.t.dim(0), w.dim(0), dx.t.dim(2), dx.t.dim(3)});
  run_forward(op, dy, w, Tensor(), dilation, k, true, dx, cfg);
}

void conv2d_backward_weight(const Tensor& x, const Tensor& dy, int dilation, const Out& dw,
                            const ConvWeightConfig& requested) {
  const char* op = "conv2d_backward_weight";
  Context& ctx = common_context(op, {{"x", &x}, {"dy", &dy}, {"dw", &dw.t}});
  require_rank(op, "x", x, 4);
  const int k = check_weights(op, dw.t, x.dim(1), x, "x", dilation);
  require_shape(op, "dy", dy, {x.dim(0), dw.t.dim(0), x.dim(2), x.dim(3)});
  ConvWeightConfig cfg = conv2d_defaults(ctx.info(), requested);
  if (requested.cob == 0 && requested.sg < 0) {
    const auto t = ctx.tuning().get(conv2d_weight_key(x.dim(0), x.dim(1), dw.t.dim(0), x.dim(2), x.dim(3),
                                                      static_cast<int>(dw.t.dim(2)), dilation));
    if (t && t->size() == 2) cfg = {(*t)[0], (*t)[1]};
  }
  KP_REQUIRE(cfg.cob >= 1 && cfg.cob <= 64 && cfg.sg >= 0 && (cfg.sg == 0 || cfg.cob % cfg.sg == 0), op,
             ": bad kernel config cob=", cfg.cob, " sg=", cfg.sg, " (cob 1-64, a multiple of sg)");
  const std::int64_t n = x.dim(0), cin = x.dim(1), cout = dw.t.dim(0), h = x.dim(2), wd = x.dim(3);
  const std::int64_t pixels = n * h * wd;
  if (pixels == 0) {  // no pixels: a zero gradient
    if (!dw.accumulate) dw.t.fill(0.0f);
    return;
  }
  const std::int64_t lane_step = std::max(8, cfg.sg);
  const std::uint32_t lx =
      static_cast<std::uint32_t>(std::clamp<std::int64_t>(round_up(cin, lane_step), lane_step, 64));
  const std::uint32_t gx = ceil_div(cin, lx), gy = ceil_div(cout, cfg.cob);
  // Enough chunks to keep a GPU busy, few enough that each has real work; a chunk's pixel loop
  // stays under the loop-trip bound and at most kMaxChunks partial sums exist at once, so very
  // large inputs run as several slices that accumulate into dw.
  constexpr std::int64_t kMaxChunkPixels = kMaxLoopTrips / 4, kMaxChunks = 256;
  const std::int64_t want = std::clamp<std::int64_t>(256 / (gx * gy), 1, std::max<std::int64_t>(1, pixels / 64));
  // Pixel pairs with 64-bit loads (conv2d_bwd_weight_wide): every pair must be 8-byte aligned
  // and lie in one row, so even width, even column offsets and even chunk bounds.
  const bool pairs = pairs_fit(ctx.info(), wd, k, dilation) && aligned8(x) && aligned8(dy);
  std::int64_t per_chunk = std::min((pixels + want - 1) / want, kMaxChunkPixels);
  if (pairs) per_chunk = round_up(per_chunk, 2);
  const std::int64_t chunks = (pixels + per_chunk - 1) / per_chunk;
  const std::int64_t slice_chunks = std::min(chunks, kMaxChunks);
  Tensor part = Tensor::empty(ctx, {slice_chunks, dw.t.numel()});
  const auto& kernel = ctx.kernel(ctx.info().int64 ? "conv2d_bwd_weight_wide" : "conv2d_bwd_weight", {lx, 1, 1},
                                  {k, cfg.cob, cfg.sg, pairs});
  for (std::int64_t begin = 0, slice = 0; begin < pixels; begin += slice_chunks * per_chunk, ++slice) {
    const std::int64_t end = std::min(pixels, begin + slice_chunks * per_chunk);
    const std::int64_t used = (end - begin + per_chunk - 1) / per_chunk;
    WeightPush p{addr(x),    addr(dy),    addr(part), u32(op, n),         u32(op, cin),   u32(op, cout),
                 u32(op, h), u32(op, wd), dilation,   u32(op, per_chunk), u32(op, begin), u32(op, end)};
    Accesses acc;
    acc.read(x).read(dy).write(part);
    launch(ctx, kernel, p, {gx, gy, u32(op, used)}, acc, op);
    reduce_leading(part.slice(0, used), 1.0f, {dw.t, dw.accumulate || slice > 0});
  }
}

void conv2d_backward_bias(const Tensor& dy, const Out& db) {
  const char* op = "conv2d_backward_bias";
  common_context(op, {{"dy", &dy}, {"db", &db.t}});
  require_rank(op, "dy", dy, 4);
  require_shape(op, "db", db.t, {dy.dim(1)});
  channel_reduce(RowReduce::sum, dy, {}, {}, db);
}

}  // namespace kp::ops
