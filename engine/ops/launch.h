// What every GPU op shares: argument checks that name the op and the fix, the output/accumulate
// pair, and recording one kernel launch with its memory accesses.
#pragma once

#include <array>
#include <cstdint>
#include <initializer_list>
#include <string_view>
#include <vector>

#include "core/error.h"
#include "engine/context.h"
#include "engine/tensor.h"

namespace kp::ops {

// A result tensor and whether the op adds into it (gradient accumulation) or overwrites it.
struct Out {
  Tensor t;
  bool accumulate = false;
};

// Argument checks. `op` and `name` appear in the message: "conv2d: w must be float32, got int32".
void require_defined(std::string_view op, std::string_view name, const Tensor& t);
void require_f32(std::string_view op, std::string_view name, const Tensor& t);
void require_rank(std::string_view op, std::string_view name, const Tensor& t, int rank);
void require_shape(std::string_view op, std::string_view name, const Tensor& t, const Shape& expected);
// All defined tensors belong to one Context; returns it.
Context& common_context(std::string_view op, std::initializer_list<std::pair<std::string_view, const Tensor*>> tensors);
// Shape to 32-bit launch arithmetic, with the limit in the message.
std::uint32_t u32(std::string_view op, std::int64_t v);

inline constexpr std::uint32_t kLocal = 256;  // 1-D workgroup size of elementwise kernels

// lavapipe (gallivm) silently ends a shader invocation's loops after 65535 trips counted over all
// its loops together. Every kernel keeps an invocation below this bound; launches that would
// exceed it are split on the host or refused with an error naming the limit.
inline constexpr std::int64_t kMaxLoopTrips = 60000;

// Workgroup size for kernels where one workgroup walks rows of `len` elements `passes` times:
// the smallest of 256, 512, 1024 (within the device limit) that stays under kMaxLoopTrips.
std::uint32_t row_local_size(std::string_view op, const Context& ctx, std::int64_t len, int passes);
inline std::uint32_t ceil_div(std::uint64_t a, std::uint64_t b) { return static_cast<std::uint32_t>((a + b - 1) / b); }

// Reads and writes of one launch, for the stream's barrier tracking.
class Accesses {
 public:
  Accesses& read(const Tensor& t) {
    if (t.defined()) list_.push_back({t.storage(), false});
    return *this;
  }
  Accesses& write(const Tensor& t) {
    if (t.defined()) list_.push_back({t.storage(), true});
    return *this;
  }
  const std::vector<Access>& list() const { return list_; }

 private:
  std::vector<Access> list_;
};

// Address for a push constant; 0 for an undefined (unused) tensor.
inline std::uint64_t addr(const Tensor& t) { return t.defined() ? t.address() : 0; }
// Whether 64-bit paired loads (shaders/pairs.glsl) may address t: views can start anywhere.
inline bool aligned8(const Tensor& t) { return addr(t) % 8 == 0; }

template <class Push>
void launch(Context& ctx, const Kernel& kernel, const Push& push, std::array<std::uint32_t, 3> groups,
            const Accesses& acc, std::string_view label) {
  static_assert(sizeof(Push) <= kPushConstantBytes, "push constants over 128 bytes");
  static_assert(sizeof(Push) % 4 == 0);
  ctx.stream().dispatch(kernel, &push, sizeof(Push), groups, acc.list(), label);
}

// A 1-D launch of `n` invocations in kLocal-wide groups.
template <class Push>
void launch_1d(Context& ctx, std::string_view shader, std::initializer_list<std::int32_t> spec, const Push& push,
               std::uint64_t n, const Accesses& acc, std::string_view label) {
  launch(ctx, ctx.kernel(shader, {kLocal, 1, 1}, spec), push, ctx.grid(ceil_div(n, kLocal)), acc, label);
}

}  // namespace kp::ops
