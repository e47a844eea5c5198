#include "engine/tensor.h"

#include <bit>
#include <limits>

#include "core/error.h"
#include "engine/context.h"

namespace kp {

const char* dtype_name(DType t) { return t == DType::f32 ? "float32" : "int32"; }

Shape::Shape(std::initializer_list<std::int64_t> dims)
    : Shape(std::span<const std::int64_t>(dims.begin(), dims.size())) {}

Shape::Shape(std::span<const std::int64_t> dims) {
  KP_REQUIRE(dims.size() <= kMaxRank, "tensor rank ", dims.size(), " is above the engine's maximum of ", kMaxRank);
  rank_ = static_cast<int>(dims.size());
  for (int i = 0; i < rank_; ++i) {
    KP_REQUIRE(dims[i] >= 0, "negative dimension ", dims[i], " in a shape");
    dims_[i] = dims[i];
  }
}

std::int64_t Shape::operator[](int i) const {
  KP_REQUIRE(i >= 0 && i < rank_, "dimension ", i, " of a shape of rank ", rank_);
  return dims_[i];
}

std::int64_t Shape::numel() const {
  std::int64_t n = 1;
  for (int i = 0; i < rank_; ++i) n *= dims_[i];
  return n;
}

bool Shape::operator==(const Shape& o) const {
  if (rank_ != o.rank_) return false;
  for (int i = 0; i < rank_; ++i)
    if (dims_[i] != o.dims_[i]) return false;
  return true;
}

std::string Shape::str() const {
  std::string s = "[";
  for (int i = 0; i < rank_; ++i) s += (i ? ", " : "") + std::to_string(dims_[i]);
  return s + "]";
}

Tensor Tensor::empty(Context& ctx, const Shape& shape, DType dtype) {
  KP_REQUIRE(shape.numel() < (std::int64_t{1} << 31), "tensor of shape ", shape.str(),
             " has more than 2^31 elements, the engine's limit");
  Tensor t;
  t.storage_ = ctx.allocate(static_cast<std::size_t>(shape.numel()) * 4);
  t.shape_ = shape;
  t.dtype_ = dtype;
  if (ctx.poison_new_tensors()) t.poison();
  return t;
}

Tensor Tensor::zeros(Context& ctx, const Shape& shape) {
  Tensor t = empty(ctx, shape);
  t.fill(0.0f);
  return t;
}

Tensor Tensor::full(Context& ctx, const Shape& shape, float value) {
  Tensor t = empty(ctx, shape);
  t.fill(value);
  return t;
}

Tensor Tensor::from(Context& ctx, const Shape& shape, std::span<const float> values) {
  Tensor t = empty(ctx, shape);
  t.upload(values);
  return t;
}

Tensor Tensor::from_ints(Context& ctx, const Shape& shape, std::span<const std::int32_t> values) {
  KP_REQUIRE(static_cast<std::int64_t>(values.size()) == shape.numel(), "from_ints: ", values.size(),
             " values for a tensor of shape ", shape.str());
  Tensor t = empty(ctx, shape, DType::i32);
  ctx.write(t.storage_, 0, values.data(), values.size() * 4);
  return t;
}

Context& Tensor::ctx() const {
  KP_REQUIRE(defined(), "use of an undefined tensor");
  return *storage_->context();
}

std::uint64_t Tensor::address() const {
  KP_REQUIRE(defined(), "use of an undefined tensor");
  return storage_->address() + byte_offset();
}

void Tensor::upload(std::span<const float> values) const {
  KP_REQUIRE(defined(), "upload into an undefined tensor");
  KP_REQUIRE(dtype_ == DType::f32, "upload of float values into an ", dtype_name(dtype_), " tensor");
  KP_REQUIRE(static_cast<std::int64_t>(values.size()) == numel(), "upload of ", values.size(),
             " values into a tensor of shape ", shape_.str(), " (", numel(), " elements)");
  ctx().write(storage_, byte_offset(), values.data(), bytes());
}

std::vector<float> Tensor::download() const {
  KP_REQUIRE(defined(), "download of an undefined tensor");
  KP_REQUIRE(dtype_ == DType::f32, "download() of an ", dtype_name(dtype_), " tensor; use download_ints()");
  std::vector<float> out(static_cast<std::size_t>(numel()));
  ctx().read(storage_, byte_offset(), out.data(), bytes());
  return out;
}

std::vector<std::vector<float>> Tensor::download_all(std::span<const Tensor> tensors) {
  std::vector<std::vector<float>> out(tensors.size());
  if (tensors.empty()) return out;
  std::vector<Context::Read> reads;
  for (std::size_t i = 0; i < tensors.size(); ++i) {
    const Tensor& t = tensors[i];
    KP_REQUIRE(t.defined(), "download of an undefined tensor");
    KP_REQUIRE(t.dtype_ == DType::f32, "download_all of an ", dtype_name(t.dtype_), " tensor");
    KP_REQUIRE(&t.ctx() == &tensors[0].ctx(), "download_all: tensors of different contexts");
    out[i].resize(static_cast<std::size_t>(t.numel()));
    reads.push_back({t.storage_, t.byte_offset(), out[i].data(), t.bytes()});
  }
  tensors[0].ctx().read_all(reads);
  return out;
}

std::vector<std::int32_t> Tensor::download_ints() const {
  KP_REQUIRE(defined(), "download of an undefined tensor");
  KP_REQUIRE(dtype_ == DType::i32, "download_ints() of a ", dtype_name(dtype_), " tensor; use download()");
  std::vector<std::int32_t> out(static_cast<std::size_t>(numel()));
  ctx().read(storage_, byte_offset(), out.data(), bytes());
  return out;
}

void Tensor::fill(float value) const {
  KP_REQUIRE(defined(), "fill of an undefined tensor");
  ctx().stream().fill(storage_, byte_offset(), bytes(), std::bit_cast<std::uint32_t>(value));
}

void Tensor::poison() const { fill(std::numeric_limits<float>::quiet_NaN()); }

Tensor Tensor::slice(std::int64_t begin, std::int64_t count) const {
  KP_REQUIRE(defined() && shape_.rank() >= 1, "slice of an undefined or rank-0 tensor");
  KP_REQUIRE(begin >= 0 && count >= 0 && begin + count <= shape_[0], "slice [", begin, ", ", begin + count,
             ") is outside dimension 0 of a tensor of shape ", shape_.str());
  std::vector<std::int64_t> dims(shape_.dims().begin(), shape_.dims().end());
  const std::int64_t inner = dims[0] ? numel() / dims[0] : 0;
  dims[0] = count;
  Tensor t = *this;
  t.shape_ = Shape(std::span<const std::int64_t>(dims));
  t.offset_ = offset_ + begin * inner;
  return t;
}

Tensor Tensor::reshape(const Shape& shape) const {
  KP_REQUIRE(defined(), "reshape of an undefined tensor");
  KP_REQUIRE(shape.numel() == numel(), "reshape of a tensor of shape ", shape_.str(), " (", numel(), " elements) to ",
             shape.str(), " (", shape.numel(), " elements)");
  Tensor t = *this;
  t.shape_ = shape;
  return t;
}

}  // namespace kp
