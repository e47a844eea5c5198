// The Context owns everything device-side: the Vulkan instance and logical device, its one compute
// queue, the memory pools, the pipelines and the command stream. Ops record into ctx.stream();
// reading a tensor back (or calling flush()) submits what was recorded and waits.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "engine/device_info.h"
#include "engine/kernel.h"
#include "engine/memory.h"
#include "engine/storage.h"
#include "engine/stream.h"
#include "engine/tuning.h"

namespace kp {

struct ContextOptions {
  // Index or name substring; empty: $KEYPOSE_DEVICE, else the first discrete GPU, else device 0.
  std::string device;
  // Record a device timestamp after every command (see Stream::set_profiling).
  bool profile = false;
  // Fill every new tensor with NaN (a recorded fill), so that an element an op fails to write
  // shows up in its result. For tests; also set by KEYPOSE_POISON=1.
  bool poison_new_tensors = false;
  // Leave shaderInt64 off where the device has it: the engine then runs its 32-bit kernels, as on
  // a device without 64-bit integers (for testing those kernels on any device).
  bool without_int64 = false;
  // This process's rank among the data-parallel ranks on this machine: without `device` and
  // $KEYPOSE_DEVICE, picks its GPU round robin (see choose_device).
  int local_rank = 0;
  // Race checking (Stream::set_race_check): barrier-free runs recorded in reverse, pushed
  // addresses checked against the declared accesses. For tests; also KEYPOSE_RACE_CHECK=1.
  bool race_check = false;
  // Device memory treated as a discrete GPU's: never mapped, so every upload and download goes
  // through a staging buffer and a copy, as it must where device-local memory is not host-visible
  // (lavapipe's is). For tests; also KEYPOSE_DISCRETE_MEMORY=1.
  bool unmapped_device_memory = false;
};

class Context {
 public:
  explicit Context(const ContextOptions& options = {});
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  const DeviceInfo& info() const { return info_; }
  bool poison_new_tensors() const { return poison_; }
  Stream& stream() { return *stream_; }
  // Submits everything recorded so far and waits for it.
  void flush() { stream_->submit_and_wait(); }

  const Kernel& kernel(std::string_view shader, std::array<std::uint32_t, 3> local,
                       std::initializer_list<std::int32_t> spec = {}) {
    return kernels_->get(shader, local, spec);
  }

  // Device memory for tensors. Out of device memory, it submits what was recorded, frees the
  // pool's empty blocks and tries once more before the error (with the sizes) goes up.
  std::shared_ptr<Storage> allocate(std::size_t bytes);
  // Host -> device. Ordered after the work recorded so far (staged through a copy when the memory
  // is not host-visible or a recorded command still uses it).
  void write(const std::shared_ptr<Storage>& dst, std::size_t offset, const void* src, std::size_t bytes);
  // Device -> host: submits the recorded work (with the copy out, where the memory is not mapped)
  // and waits.
  void read(const std::shared_ptr<Storage>& src, std::size_t offset, void* dst, std::size_t bytes);
  // Several reads, one submit for all (a discrete GPU's copies out join the recorded work).
  struct Read {
    std::shared_ptr<Storage> src;
    std::size_t offset = 0;
    void* dst = nullptr;
    std::size_t bytes = 0;
  };
  void read_all(std::span<const Read> reads);

  // Measured kernel variant choices for this device (see ops::tune_conv2d).
  TuningCache& tuning() { return *tuning_; }

  MemoryStats memory_stats() const { return device_pool_->stats(); }
  void reset_peak_memory() { device_pool_->reset_peak(); }
  // Frees device memory blocks that hold no tensor.
  void trim_memory();

  // Rounds a 1-D launch of `items` workgroups into the device's grid limits: {x, y, 1} with
  // x * y >= items. Shaders recover the flat index with kp_flat_group() (shaders/common.glsl).
  std::array<std::uint32_t, 3> grid(std::uint64_t items) const;

 private:
  std::uint64_t next_storage_id() { return ++storage_ids_; }
  // A storage of `pool`, with one retry after freeing cached blocks when the memory runs out.
  std::shared_ptr<Storage> new_storage(const std::shared_ptr<MemoryPool>& pool, std::size_t bytes, bool device);

  DeviceInfo info_;
  VkInstance instance_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  VkPipelineCache pipeline_cache_ = VK_NULL_HANDLE;
  std::string pipeline_cache_path_;
  std::shared_ptr<MemoryPool> device_pool_, staging_pool_;
  std::unique_ptr<KernelCache> kernels_;
  std::unique_ptr<Stream> stream_;
  std::unique_ptr<TuningCache> tuning_;
  std::atomic<std::uint64_t> storage_ids_{0};
  bool poison_ = false;
};

}  // namespace kp
