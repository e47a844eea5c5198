#include "engine/ops/reduce.h"

namespace kp::ops {

namespace {

struct RowsPush {
  std::uint64_t a, b, m, o;
  std::uint32_t rows, len, total, channels;
  float scale;
  std::uint32_t accumulate;
};

struct LeadingPush {
  std::uint64_t a, o;
  std::uint32_t k, m;
  float scale;
  std::uint32_t accumulate;
};

struct RowMinPush {
  std::uint64_t a, g, o, arg;
  std::uint32_t rows, len, accumulate;
};

struct BroadcastPush {
  std::uint64_t s, a, o;
  std::uint32_t n, len;
  float alpha;
  std::uint32_t accumulate;
};

// Rows this long or more are first split into partial sums, so that a whole-tensor sum spreads
// over many workgroups instead of one.
constexpr std::int64_t kChunk = 4096;

bool uses_b(RowReduce m) { return m == RowReduce::dot || m == RowReduce::centered_dot; }
bool uses_m(RowReduce m) { return m == RowReduce::centered_squares || m == RowReduce::centered_dot; }

}  // namespace

void reduce_rows(RowReduce mode, const Tensor& a, const Tensor& b, const Tensor& m, std::int64_t len,
                 std::int64_t channels, float scale, const Out& out) {
  const char* op = "reduce_rows";
  Context& ctx = common_context(op, {{"a", &a}, {"b", &b}, {"m", &m}, {"out", &out.t}});
  require_f32(op, "a", a);
  require_f32(op, "out", out.t);
  KP_REQUIRE(len > 0, op, ": row length must be positive, got ", len);
  const std::int64_t rows = (a.numel() + len - 1) / len;
  KP_REQUIRE(out.t.numel() == rows, op, ": out has ", out.t.numel(), " elements for ", rows, " rows of ", len);
  if (uses_b(mode)) {
    require_f32(op, "b", b);
    KP_REQUIRE(b.numel() == a.numel(), op, ": b has ", b.numel(), " elements, a has ", a.numel());
  }
  if (uses_m(mode)) {
    require_f32(op, "m", m);
    KP_REQUIRE(channels > 0 && m.numel() == channels, op, ": m has ", m.numel(), " elements for ", channels,
               " channels");
  }
  RowsPush p{addr(a),
             uses_b(mode) ? addr(b) : 0,
             uses_m(mode) ? addr(m) : 0,
             addr(out.t),
             u32(op, rows),
             u32(op, len),
             u32(op, a.numel()),
             u32(op, std::max<std::int64_t>(channels, 1)),
             scale,
             out.accumulate};
  Accesses acc;
  acc.read(a).write(out.t);
  if (uses_b(mode)) acc.read(b);
  if (uses_m(mode)) acc.read(m);
  if (out.accumulate) acc.read(out.t);
  const std::uint32_t local = row_local_size(op, ctx, len, 1);
  launch(ctx, ctx.kernel("reduce_rows", {local, 1, 1}, {static_cast<std::int32_t>(mode)}), p, ctx.grid(rows), acc, op);
}

void reduce_leading(const Tensor& a, float scale, const Out& out) {
  const char* op = "reduce_leading";
  Context& ctx = common_context(op, {{"a", &a}, {"out", &out.t}});
  require_f32(op, "a", a);
  require_f32(op, "out", out.t);
  const std::int64_t m = out.t.numel();
  KP_REQUIRE(m > 0 && a.numel() % m == 0, op, ": a has ", a.numel(), " elements, not a multiple of out's ", m);
  KP_REQUIRE(a.numel() / m <= kMaxLoopTrips, op, ": summing ", a.numel() / m, " rows exceeds the kernel's limit of ",
             kMaxLoopTrips, " (a batch that large needs splitting)");
  LeadingPush p{addr(a), addr(out.t), u32(op, a.numel() / m), u32(op, m), scale, out.accumulate};
  Accesses acc;
  acc.read(a).write(out.t);
  if (out.accumulate) acc.read(out.t);
  launch_1d(ctx, "reduce_leading", {}, p, m, acc, op);
}

void sum_into(RowReduce mode, const Tensor& x, float scale, const Out& out) {
  require_f32("sum", "x", x);
  KP_REQUIRE(!uses_b(mode) && !uses_m(mode), "sum: mode needs a second operand");
  KP_REQUIRE(out.t.defined() && out.t.numel() == 1, "sum: out must have one element");
  if (x.numel() <= kChunk) {
    reduce_rows(mode, x, {}, {}, std::max<std::int64_t>(x.numel(), 1), 1, scale, out);
    return;
  }
  // Partial sums of chunks, then the sum of the partials.
  const std::int64_t rows = (x.numel() + kChunk - 1) / kChunk;
  Tensor partial = Tensor::empty(x.ctx(), {rows});
  reduce_rows(mode, x, {}, {}, kChunk, 1, 1.0f, {partial});
  sum_into(RowReduce::sum, partial, scale, out);
}

Tensor sum(const Tensor& x) {
  require_f32("sum", "x", x);
  Tensor o = Tensor::empty(x.ctx(), {1});
  sum_into(RowReduce::sum, x, 1.0f, {o});
  return o;
}

Tensor sum_squares(const Tensor& x) {
  require_f32("sum_squares", "x", x);
  Tensor o = Tensor::empty(x.ctx(), {1});
  sum_into(RowReduce::sum_squares, x, 1.0f, {o});
  return o;
}

void channel_reduce(RowReduce mode, const Tensor& x, const Tensor& b, const Tensor& m, const Out& out) {
  require_rank("channel_reduce", "x", x, 4);
  const std::int64_t n = x.dim(0), c = x.dim(1), hw = x.dim(2) * x.dim(3);
  KP_REQUIRE(out.t.defined() && out.t.numel() == c, "channel_reduce: out must have ", c, " elements");
  // Rows of one (n, c) plane, then the sum over n.
  Tensor per_plane = Tensor::empty(x.ctx(), {n, c});
  reduce_rows(mode, x, b, m, std::max<std::int64_t>(hw, 1), c, 1.0f, {per_plane});
  reduce_leading(per_plane, 1.0f, out);
}

Tensor channel_sum(const Tensor& x) {
  require_rank("channel_sum", "x", x, 4);
  Tensor o = Tensor::empty(x.ctx(), {x.dim(1)});
  channel_reduce(RowReduce::sum, x, {}, {}, {o});
  return o;
}

Tensor spatial_mean(const Tensor& x) {
  require_rank("spatial_mean", "x", x, 4);
  const std::int64_t hw = x.dim(2) * x.dim(3);
  KP_REQUIRE(hw > 0, "spatial_mean: x has an empty image, shape ", x.shape().str());
  Tensor o = Tensor::empty(x.ctx(), {x.dim(0), x.dim(1)});
  reduce_rows(RowReduce::sum, x, {}, {}, hw, 1, 1.0f / static_cast<float>(hw), {o});
  return o;
}

void spatial_mean_backward(const Tensor& dy, const Out& dx) {
  require_rank("spatial_mean_backward", "dx", dx.t, 4);
  const std::int64_t hw = dx.t.dim(2) * dx.t.dim(3);
  require_shape("spatial_mean_backward", "dy", dy, {dx.t.dim(0), dx.t.dim(1)});
  broadcast_rows(dy, {}, hw, 1.0f / static_cast<float>(hw), dx);
}

RowMin row_min(const Tensor& x) {
  const char* op = "row_min";
  require_rank(op, "x", x, 2);
  KP_REQUIRE(x.dim(1) >= 1 && x.dim(1) <= kMaxLoopTrips, op, ": rows of ", x.dim(1), " values (1 to ", kMaxLoopTrips,
             ")");
  Context& ctx = x.ctx();
  RowMin m{Tensor::empty(ctx, {x.dim(0)}), Tensor::empty(ctx, {x.dim(0)}, DType::i32)};
  RowMinPush p{addr(x), 0, addr(m.value), addr(m.arg), u32(op, x.dim(0)), u32(op, x.dim(1)), 0};
  Accesses acc;
  acc.read(x).write(m.value).write(m.arg);
  launch_1d(ctx, "row_min", {0}, p, x.dim(0), acc, op);
  return m;
}

void row_min_backward(const RowMin& m, const Tensor& g, const Out& dx) {
  const char* op = "row_min_backward";
  Context& ctx = common_context(op, {{"value", &m.value}, {"g", &g}, {"dx", &dx.t}});
  require_rank(op, "dx", dx.t, 2);
  require_shape(op, "g", g, {dx.t.dim(0)});
  KP_REQUIRE(m.arg.defined() && m.arg.dtype() == DType::i32 && m.arg.numel() == dx.t.dim(0), op,
             ": arg must be the int32 positions from row_min");
  RowMinPush p{0, addr(g), addr(dx.t), addr(m.arg), u32(op, dx.t.dim(0)), u32(op, dx.t.dim(1)), dx.accumulate};
  Accesses acc;
  acc.read(g).read(m.arg).write(dx.t);
  if (dx.accumulate) acc.read(dx.t);
  launch_1d(ctx, "row_min", {1}, p, dx.t.numel(), acc, op);
}

void broadcast_rows(const Tensor& s, const Tensor& a, std::int64_t len, float alpha, const Out& out) {
  const char* op = "broadcast_rows";
  Context& ctx = common_context(op, {{"s", &s}, {"a", &a}, {"out", &out.t}});
  require_f32(op, "s", s);
  require_f32(op, "out", out.t);
  KP_REQUIRE(len > 0 && s.numel() * len == out.t.numel(), op, ": ", s.numel(), " rows of ", len, " do not cover out's ",
             out.t.numel(), " elements");
  if (a.defined()) {
    require_f32(op, "a", a);
    KP_REQUIRE(a.numel() == out.t.numel(), op, ": a has ", a.numel(), " elements, out has ", out.t.numel());
  }
  BroadcastPush p{addr(s), addr(a), addr(out.t), u32(op, out.t.numel()), u32(op, len), alpha, out.accumulate};
  Accesses acc;
  acc.read(s).read(a).write(out.t);
  if (out.accumulate) acc.read(out.t);
  launch_1d(ctx, "broadcast", {a.defined() ? 1 : 0}, p, out.t.numel(), acc, op);
}

}  // namespace kp::ops
