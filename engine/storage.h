// A Storage is one sub-allocation of device memory: what a Tensor's elements live in. It is freed
// back to its pool when the last reference goes, which the Stream delays until the GPU work that
// uses it has finished.
#pragma once

#include <cstdint>
#include <memory>

#include "engine/memory.h"

namespace kp {

class Context;

class Storage {
 public:
  Storage(std::shared_ptr<MemoryPool> pool, std::size_t bytes, Context* ctx, std::uint64_t id);
  ~Storage();
  Storage(const Storage&) = delete;
  Storage& operator=(const Storage&) = delete;

  std::size_t bytes() const { return bytes_; }
  VkBuffer buffer() const { return alloc_.block->buffer; }
  VkDeviceSize offset() const { return alloc_.offset; }
  std::uint64_t address() const { return alloc_.block->address + alloc_.offset; }
  // Host pointer when the memory is host-visible, else nullptr.
  void* mapped() const {
    return alloc_.block->mapped ? static_cast<char*>(alloc_.block->mapped) + alloc_.offset : nullptr;
  }
  Context* context() const { return ctx_; }
  std::uint64_t id() const { return id_; }

 private:
  std::shared_ptr<MemoryPool> pool_;
  MemoryPool::Allocation alloc_;
  std::size_t bytes_;
  Context* ctx_;
  std::uint64_t id_;
};

}  // namespace kp
