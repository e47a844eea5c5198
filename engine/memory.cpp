#include "engine/memory.h"

#include "core/error.h"
#include "engine/fault_injection.h"
#include "engine/vk_check.h"

namespace kp {

namespace {
VkDeviceSize align_up(VkDeviceSize v, VkDeviceSize a) { return (v + a - 1) / a * a; }
std::string mib(std::uint64_t bytes) { return detail::concat(static_cast<double>(bytes) / (1024.0 * 1024.0), " MiB"); }
}  // namespace

MemoryPool::MemoryPool(std::string name, VkDevice device, std::uint32_t memory_type, bool host_visible,
                       VkDeviceSize block_size, VkDeviceSize max_allocation, VkDeviceSize alignment)
    : name_(std::move(name)),
      device_(device),
      memory_type_(memory_type),
      host_visible_(host_visible),
      block_size_(std::min(block_size, max_allocation)),
      max_allocation_(max_allocation),
      alignment_(alignment) {}

MemoryPool::~MemoryPool() { destroy_all(); }

void MemoryPool::destroy_all() {
  std::lock_guard lock(mutex_);
  if (dead_) return;
  for (auto& b : blocks_) destroy_block(b.get());
  dead_ = true;
}

MemoryPool::Block* MemoryPool::new_block(VkDeviceSize size, bool dedicated) {
  auto block = std::make_unique<Block>();
  block->size = size;
  block->dedicated = dedicated;

  VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bci.size = size;
  bci.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT |
              VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT;
  bci.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  vk_check(vkCreateBuffer(device_, &bci, nullptr, &block->buffer), "vkCreateBuffer");

  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(device_, block->buffer, &req);
  VkMemoryAllocateFlagsInfo flags{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_FLAGS_INFO};
  flags.flags = VK_MEMORY_ALLOCATE_DEVICE_ADDRESS_BIT;
  VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  mai.pNext = &flags;
  mai.allocationSize = req.size;
  mai.memoryTypeIndex = memory_type_;
  VkResult r = injected_result("vkAllocateMemory");
  if (r == VK_SUCCESS) r = vkAllocateMemory(device_, &mai, nullptr, &block->memory);
  if (r != VK_SUCCESS) {
    vkDestroyBuffer(device_, block->buffer, nullptr);
    const std::string what =
        detail::concat("out of ", name_, " memory: could not allocate a block of ", mib(req.size), " (",
                       vk_result_name(r), "); in use ", mib(stats_.in_use), " of ", mib(stats_.reserved),
                       " reserved. Use a smaller batch or model, or a device with more memory");
    if (r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY) throw OutOfMemory(what);
    throw Error(what);
  }
  vk_check(vkBindBufferMemory(device_, block->buffer, block->memory, 0), "vkBindBufferMemory");
  VkBufferDeviceAddressInfo ai{VK_STRUCTURE_TYPE_BUFFER_DEVICE_ADDRESS_INFO};
  ai.buffer = block->buffer;
  block->address = vkGetBufferDeviceAddress(device_, &ai);
  if (host_visible_) vk_check(vkMapMemory(device_, block->memory, 0, VK_WHOLE_SIZE, 0, &block->mapped), "vkMapMemory");
  block->free[0] = size;
  stats_.reserved += size;
  stats_.blocks++;
  blocks_.push_back(std::move(block));
  return blocks_.back().get();
}

void MemoryPool::destroy_block(Block* b) {
  if (b->mapped) vkUnmapMemory(device_, b->memory);
  vkDestroyBuffer(device_, b->buffer, nullptr);
  vkFreeMemory(device_, b->memory, nullptr);
}

MemoryPool::Allocation MemoryPool::allocate(VkDeviceSize bytes) {
  std::lock_guard lock(mutex_);
  KP_REQUIRE(!dead_, "allocation from the ", name_, " memory pool after its Context was destroyed");
  const VkDeviceSize size = align_up(std::max<VkDeviceSize>(bytes, 1), alignment_);
  if (size > max_allocation_)
    throw Error(detail::concat("tensor of ", mib(bytes), " exceeds this device's largest single allocation (",
                               mib(max_allocation_), ", maxMemoryAllocationSize); split the batch"));
  Block* chosen = nullptr;
  VkDeviceSize offset = 0;
  if (size <= block_size_ / 2) {
    for (auto& b : blocks_) {
      if (b->dedicated) continue;
      for (auto& [off, len] : b->free) {
        if (len >= size) {
          chosen = b.get();
          offset = off;
          break;
        }
      }
      if (chosen) break;
    }
    if (!chosen) {
      chosen = new_block(block_size_, false);
      offset = 0;
    }
  } else {
    // Large tensors get their own block; reuse an empty dedicated block that fits.
    for (auto& b : blocks_) {
      if (b->dedicated && b->free.size() == 1 && b->free.begin()->second == b->size && b->size >= size &&
          b->size <= size + size / 4) {
        chosen = b.get();
        break;
      }
    }
    if (!chosen) chosen = new_block(size, true);
    offset = 0;
  }
  auto it = chosen->free.find(offset);
  const VkDeviceSize len = it->second;
  chosen->free.erase(it);
  if (len > size) chosen->free[offset + size] = len - size;
  stats_.in_use += size;
  stats_.peak = std::max(stats_.peak, stats_.in_use);
  return {chosen, offset, size};
}

void MemoryPool::release(const Allocation& a) {
  if (!a.block) return;
  std::lock_guard lock(mutex_);
  auto& fl = a.block->free;
  auto [it, inserted] = fl.emplace(a.offset, a.size);
  (void)inserted;
  // Coalesce with the following and the preceding free range.
  auto next = std::next(it);
  if (next != fl.end() && it->first + it->second == next->first) {
    it->second += next->second;
    fl.erase(next);
  }
  if (it != fl.begin()) {
    auto prev = std::prev(it);
    if (prev->first + prev->second == it->first) {
      prev->second += it->second;
      fl.erase(it);
    }
  }
  stats_.in_use -= a.size;
}

void MemoryPool::trim() {
  std::lock_guard lock(mutex_);
  if (dead_) return;
  for (auto it = blocks_.begin(); it != blocks_.end();) {
    Block* b = it->get();
    if (b->free.size() == 1 && b->free.begin()->second == b->size) {
      stats_.reserved -= b->size;
      stats_.blocks--;
      destroy_block(b);
      it = blocks_.erase(it);
    } else {
      ++it;
    }
  }
}

MemoryStats MemoryPool::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

void MemoryPool::reset_peak() {
  std::lock_guard lock(mutex_);
  stats_.peak = stats_.in_use;
}

}  // namespace kp
