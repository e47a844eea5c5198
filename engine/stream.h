// Command recording. Everything an op does (dispatches, copies, fills) is recorded into one
// command buffer; a barrier is inserted only where a command touches memory that an earlier,
// unbarriered command wrote (or writes memory an earlier one read). submit_and_wait() sends the
// whole step at once and waits. The host may drop temporaries while the GPU still needs them: a
// dropped device storage's memory is reused at once, behind a barrier (engine/recording.h), and
// staging storages are kept alive until the submit.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <unordered_set>
#include <vector>

#include "engine/device_info.h"
#include "engine/kernel.h"
#include "engine/recording.h"
#include "engine/storage.h"

namespace kp {

struct Access {
  std::shared_ptr<Storage> storage;
  bool write = false;
};

struct DispatchTime {
  std::string label;
  double ms = 0;  // device time
};

class Stream {
 public:
  Stream(VkDevice device, VkQueue queue, const DeviceInfo& info, const KernelCache& kernels);
  ~Stream();
  Stream(const Stream&) = delete;
  Stream& operator=(const Stream&) = delete;

  void dispatch(const Kernel& kernel, const void* push, std::uint32_t push_bytes, std::array<std::uint32_t, 3> groups,
                std::span<const Access> accesses, std::string_view label);
  void copy(const std::shared_ptr<Storage>& src, VkDeviceSize src_offset, const std::shared_ptr<Storage>& dst,
            VkDeviceSize dst_offset, VkDeviceSize bytes);
  // Fills bytes (a multiple of 4) with the 32-bit pattern.
  void fill(const std::shared_ptr<Storage>& dst, VkDeviceSize offset, VkDeviceSize bytes, std::uint32_t pattern);

  bool empty() const { return recorded_ == 0; }
  std::size_t recorded() const { return recorded_; }
  // Recorded commands use the storage or (aliased) its memory: the host must not write it yet.
  bool references(const Storage& s) const;
  // The ledger device storages report to (Context::allocate hands it to each).
  const std::shared_ptr<Recording>& recording() const { return ledger_; }
  // A new device storage: when it reuses memory that recorded commands still use, its first
  // command waits on a barrier.
  void adopt(const Storage& s);

  // Submits what was recorded (nothing when empty) and waits for it.
  void submit_and_wait();

  // With profiling on, every command is followed by a barrier and a timestamp, so the per-command
  // device times in last_profile() do not overlap.
  void set_profiling(bool on) { profiling_ = on && info_.timestamps; }
  bool profiling() const { return profiling_; }
  const std::vector<DispatchTime>& last_profile() const { return last_profile_; }
  // Host wall time of the last submit_and_wait, in ms.
  double last_submit_ms() const { return last_submit_ms_; }
  // Device time of the last submit: the profiled commands' sum, or the wall time unprofiled.
  double last_device_ms() const;
  // Queue submissions so far (tests check that a training step is one submit).
  std::uint64_t submits() const { return submits_; }

  // Names prefixed to the labels of the commands recorded meanwhile ("trunk.3/conv2d"), for
  // per-layer profiles. Use through StreamScope.
  void push_scope(std::string name) { scopes_.push_back(std::move(name)); }
  void pop_scope() { scopes_.pop_back(); }
  // The current scopes joined by '/' ("" outside any).
  std::string scope() const;

 private:
  void begin_if_needed();
  void track(std::span<const Access> accesses);
  void after_command(std::string_view label);
  void barrier();

  VkDevice device_;
  VkQueue queue_;
  const DeviceInfo& info_;
  const KernelCache& kernels_;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  VkQueryPool queries_ = VK_NULL_HANDLE;
  std::uint32_t query_capacity_ = 0;
  bool recording_ = false;
  std::size_t recorded_ = 0;
  std::shared_ptr<Recording> ledger_ = std::make_shared<Recording>();
  std::vector<std::shared_ptr<Storage>> keep_;  // staging storages used by recorded commands
  std::unordered_set<std::uint64_t> keep_ids_;
  std::unordered_set<std::uint64_t> written_, read_;  // since the last barrier
  bool profiling_ = false;
  std::vector<std::string> profile_labels_;
  std::vector<DispatchTime> last_profile_;
  double last_submit_ms_ = 0;
  std::uint64_t submits_ = 0;
  std::vector<std::string> scopes_;
  double timeout_s_ = 600;
};

class StreamScope {
 public:
  StreamScope(Stream& s, std::string name) : s_(s) { s_.push_scope(std::move(name)); }
  ~StreamScope() { s_.pop_scope(); }
  StreamScope(const StreamScope&) = delete;
  StreamScope& operator=(const StreamScope&) = delete;

 private:
  Stream& s_;
};

}  // namespace kp
