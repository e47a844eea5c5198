// A Storage is one sub-allocation of device memory: what a Tensor's elements live in. It goes back
// to its pool when the last reference goes. Device storages tell the open Recording (which then
// orders any reuse of the memory after the commands still using it); staging storages, which the
// host fills while recording, are kept alive by the Stream until the submit instead.
#pragma once

#include <cstdint>
#include <memory>

#include "engine/memory.h"
#include "engine/recording.h"

namespace kp {

class Context;

class Storage {
 public:
  // recording: null for memory the host writes while recording (staging).
  Storage(std::shared_ptr<MemoryPool> pool, std::size_t bytes, Context* ctx, std::uint64_t id,
          std::shared_ptr<Recording> recording = nullptr);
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
  const MemoryPool::Allocation& allocation() const { return alloc_; }
  // Its memory may be reused while the commands that use it are still only recorded.
  bool reusable_in_recording() const { return recording_ != nullptr; }

 private:
  std::shared_ptr<MemoryPool> pool_;
  MemoryPool::Allocation alloc_;
  std::size_t bytes_;
  Context* ctx_;
  std::uint64_t id_;
  std::shared_ptr<Recording> recording_;
};

}  // namespace kp
