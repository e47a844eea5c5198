// Tensor: a shape, a dtype and contiguous elements (row-major, NCHW for images) in device memory.
// Copies share storage; slice() and reshape() are views. The engine computes in float32; int32
// tensors exist for index data and are rejected by the float ops with a clear error.
#pragma once

#include <array>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "engine/storage.h"

namespace kp {

class Context;

enum class DType { f32, i32 };
const char* dtype_name(DType t);

class Shape {
 public:
  static constexpr int kMaxRank = 4;
  Shape() = default;
  Shape(std::initializer_list<std::int64_t> dims);
  explicit Shape(std::span<const std::int64_t> dims);

  int rank() const { return rank_; }
  std::int64_t operator[](int i) const;
  std::int64_t numel() const;
  bool operator==(const Shape& o) const;
  bool operator!=(const Shape& o) const { return !(*this == o); }
  std::string str() const;  // "[2, 6, 120, 180]"
  std::span<const std::int64_t> dims() const { return {dims_.data(), static_cast<std::size_t>(rank_)}; }

 private:
  std::array<std::int64_t, kMaxRank> dims_{};
  int rank_ = 0;
};

class Tensor {
 public:
  Tensor() = default;  // undefined: defined() is false

  static Tensor empty(Context& ctx, const Shape& shape, DType dtype = DType::f32);
  static Tensor zeros(Context& ctx, const Shape& shape);
  static Tensor full(Context& ctx, const Shape& shape, float value);
  static Tensor from(Context& ctx, const Shape& shape, std::span<const float> values);
  static Tensor from_ints(Context& ctx, const Shape& shape, std::span<const std::int32_t> values);

  bool defined() const { return storage_ != nullptr; }
  const Shape& shape() const { return shape_; }
  DType dtype() const { return dtype_; }
  std::int64_t numel() const { return shape_.numel(); }
  std::size_t bytes() const { return static_cast<std::size_t>(numel()) * 4; }
  Context& ctx() const;
  std::int64_t dim(int i) const { return shape_[i]; }

  // Device address of the first element, for push constants.
  std::uint64_t address() const;
  const std::shared_ptr<Storage>& storage() const { return storage_; }
  std::size_t byte_offset() const { return static_cast<std::size_t>(offset_) * 4; }

  // Host transfers; both are ordered with the commands recorded on the context's stream.
  void upload(std::span<const float> values) const;
  std::vector<float> download() const;
  std::vector<std::int32_t> download_ints() const;
  // Several float tensors of one context, with one submit (a step's losses on a discrete GPU).
  static std::vector<std::vector<float>> download_all(std::span<const Tensor> tensors);

  // Recorded fills.
  void fill(float value) const;
  // Fills with quiet NaN: tests poison outputs so that an element a kernel fails to write shows.
  void poison() const;

  // View of `count` entries of dimension 0 starting at `begin` (a batch slice).
  Tensor slice(std::int64_t begin, std::int64_t count) const;
  // View with another shape of the same element count.
  Tensor reshape(const Shape& shape) const;

 private:
  std::shared_ptr<Storage> storage_;
  Shape shape_;
  DType dtype_ = DType::f32;
  std::int64_t offset_ = 0;  // in elements
};

}  // namespace kp
