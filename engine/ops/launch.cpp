#include "engine/ops/launch.h"

namespace kp::ops {

void require_defined(std::string_view op, std::string_view name, const Tensor& t) {
  KP_REQUIRE(t.defined(), op, ": ", name, " is an undefined tensor; pass a tensor created with Tensor::empty/from");
}

void require_f32(std::string_view op, std::string_view name, const Tensor& t) {
  require_defined(op, name, t);
  KP_REQUIRE(t.dtype() == DType::f32, op, ": ", name, " must be float32, got ", dtype_name(t.dtype()), " (shape ",
             t.shape().str(), ")");
}

void require_rank(std::string_view op, std::string_view name, const Tensor& t, int rank) {
  require_f32(op, name, t);
  KP_REQUIRE(t.shape().rank() == rank, op, ": ", name, " must have rank ", rank, ", got shape ", t.shape().str(),
             rank == 4 ? " (expected N, C, H, W)" : "");
}

void require_shape(std::string_view op, std::string_view name, const Tensor& t, const Shape& expected) {
  require_f32(op, name, t);
  KP_REQUIRE(t.shape() == expected, op, ": ", name, " has shape ", t.shape().str(), ", expected ", expected.str());
}

Context& common_context(std::string_view op,
                        std::initializer_list<std::pair<std::string_view, const Tensor*>> tensors) {
  Context* ctx = nullptr;
  std::string_view first;
  for (auto& [name, t] : tensors) {
    if (!t->defined()) continue;
    if (!ctx) {
      ctx = &t->ctx();
      first = name;
    } else {
      KP_REQUIRE(&t->ctx() == ctx, op, ": ", name, " belongs to another Context than ", first, " (device '",
                 t->ctx().info().name, "' vs '", ctx->info().name,
                 "'); create both on one Context or copy via download()/upload()");
    }
  }
  KP_REQUIRE(ctx, op, ": no defined tensor among its arguments");
  return *ctx;
}

std::uint32_t row_local_size(std::string_view op, const Context& ctx, std::int64_t len, int passes) {
  const std::uint32_t max_local = std::min<std::uint32_t>(1024, ctx.info().max_workgroup_invocations);
  for (std::uint32_t local = kLocal; local <= max_local; local *= 2)
    if (passes * ((len + local - 1) / local) + 64 <= kMaxLoopTrips) return local;
  const std::int64_t limit = (kMaxLoopTrips - 64) / passes * max_local;
  throw Error(detail::concat(op, ": rows of ", len, " elements exceed the kernel's limit of ", limit,
                             " per row (one workgroup per row); split the maps into smaller ones"));
}

std::uint32_t u32(std::string_view op, std::int64_t v) {
  KP_REQUIRE(v >= 0 && v <= 0xffffffffll, op, ": size ", v, " does not fit the kernels' 32-bit indexing");
  return static_cast<std::uint32_t>(v);
}

}  // namespace kp::ops
