// Device memory: a few large VkDeviceMemory blocks, each wrapped by one VkBuffer with a device
// address, sub-allocated with a first-fit free list. Shaders reach tensors through buffer device
// addresses, so no descriptor (and no maxStorageBufferRange limit) stands between a kernel and a
// tensor of any size up to maxMemoryAllocationSize.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/error.h"

namespace kp {

// The device (or host) had no memory for a new block: Context::allocate releases cached blocks
// and retries once before it lets this through.
class OutOfMemory : public Error {
 public:
  using Error::Error;
};

struct MemoryStats {
  std::uint64_t reserved = 0;  // bytes of VkDeviceMemory held
  std::uint64_t in_use = 0;    // bytes handed out
  std::uint64_t peak = 0;      // highest in_use since creation or reset_peak()
  std::uint64_t blocks = 0;
};

class MemoryPool {
 public:
  struct Block {
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceAddress address = 0;
    void* mapped = nullptr;
    VkDeviceSize size = 0;
    bool dedicated = false;
    std::map<VkDeviceSize, VkDeviceSize> free;  // offset -> size
  };
  struct Allocation {
    Block* block = nullptr;
    VkDeviceSize offset = 0;
    VkDeviceSize size = 0;
  };

  // name: for messages ("device", "staging"). A block is block_size bytes; larger requests get a
  // block of their own. max_allocation: the device's maxMemoryAllocationSize.
  MemoryPool(std::string name, VkDevice device, std::uint32_t memory_type, bool host_visible, VkDeviceSize block_size,
             VkDeviceSize max_allocation, VkDeviceSize alignment);
  ~MemoryPool();
  MemoryPool(const MemoryPool&) = delete;
  MemoryPool& operator=(const MemoryPool&) = delete;

  Allocation allocate(VkDeviceSize bytes);
  void release(const Allocation& a);
  // Frees blocks with nothing allocated in them.
  void trim();
  // Frees every Vulkan object now (the device is going away); later releases are bookkeeping.
  void destroy_all();

  MemoryStats stats() const;
  void reset_peak();
  bool host_visible() const { return host_visible_; }

 private:
  Block* new_block(VkDeviceSize size, bool dedicated);
  void destroy_block(Block* b);

  std::string name_;
  VkDevice device_;
  std::uint32_t memory_type_;
  bool host_visible_;
  VkDeviceSize block_size_, max_allocation_, alignment_;
  std::vector<std::unique_ptr<Block>> blocks_;
  MemoryStats stats_;
  bool dead_ = false;
  mutable std::mutex mutex_;
};

}  // namespace kp
