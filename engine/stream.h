// Command recording. Everything an op does (dispatches, copies, fills) is recorded into one
// command buffer; a barrier is inserted only where a command touches memory that an earlier,
// unbarriered command wrote (or writes memory an earlier one read). submit_and_wait() sends the
// whole step at once and waits. The host may drop temporaries while the GPU still needs them: a
// dropped device storage's memory is reused at once, behind a barrier (engine/recording.h), and
// staging storages are kept alive until the submit.
//
// Race checking (set_race_check, ContextOptions::race_check, KEYPOSE_RACE_CHECK=1): what lavapipe
// forgives and a GPU does not. Lavapipe runs a command buffer's commands one after another, so a
// missing barrier never shows there; in this mode every run of commands between two barriers is
// recorded in reverse order, so two commands the tracker let run unordered really run in the
// other order, and a dependency it missed gives wrong results. And every push-constant word that
// is the device address of a live storage must belong to a storage the launch declared in its
// accesses, else the dispatch throws naming the op.
//
// A fault of the device (VK_ERROR_DEVICE_LOST, or a submit that does not finish within
// KEYPOSE_GPU_TIMEOUT_S) leaves the stream dead: the command buffer may still be in the GPU's
// hands, so it is never reused, nothing it used is released early, and every later call throws
// naming the first fault.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <cstdint>
#include <functional>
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
  // Many copies between two storages in one command (offsets within each storage): a window of
  // an image, row by row.
  void copy(const std::shared_ptr<Storage>& src, const std::shared_ptr<Storage>& dst,
            std::vector<VkBufferCopy> regions);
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
  void set_profiling(bool on);
  bool profiling() const { return profiling_; }
  const std::vector<DispatchTime>& last_profile() const { return last_profile_; }
  // Host wall time of the last submit_and_wait, in ms.
  double last_submit_ms() const { return last_submit_ms_; }
  // Device time of the last submit: the profiled commands' sum, or the wall time unprofiled.
  double last_device_ms() const;
  // Queue submissions so far (tests check that a training step is one submit).
  std::uint64_t submits() const { return submits_; }

  // Watchdogs: a GPU driver ends a submit that runs too long (amdgpu's graphics ring after about
  // 10 s, NVIDIA's a few seconds on a GPU driving a display). With a budget, a submit that took
  // longer than `ms` makes later recordings submit every so many commands (from its measured time
  // per command), so each stays near the budget; 0: one submit per flush, whatever it takes.
  void set_submit_budget_ms(double ms) { budget_ms_ = ms; }
  // Submit (and wait) after every `commands` recorded commands; 0: never. Set by the budget, or
  // directly (tests).
  void set_split_after(std::size_t commands) { split_after_ = commands; }
  std::size_t split_after() const { return split_after_; }

  void set_race_check(bool on) { race_check_ = on; }
  bool race_check() const { return race_check_; }
  // The device fault that ended this stream; empty while it works.
  const std::string& dead() const { return dead_; }
  // Throws naming that fault, once there is one.
  void require_alive() const;
  // Live device storages, for the race check's address test (Context::allocate registers them).
  const std::shared_ptr<Recording>& live() const { return ledger_; }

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
  // Records a command now, or (race checking) keeps it for flush_reversed() at the next barrier.
  void record(std::function<void(VkCommandBuffer)> command);
  void flush_reversed();
  // vkWaitForFences on fence_ up to timeout_s_ of the process's running time (not its stopped time).
  VkResult wait_for_fence();
  // Throws when a push-constant word addresses a live storage missing from `accesses`.
  void check_addresses(const void* push, std::uint32_t push_bytes, std::span<const Access> accesses,
                       std::string_view label) const;
  // Marks the stream dead with `what` and throws it.
  [[noreturn]] void fail(const std::string& what);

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
  double budget_ms_ = 0;
  std::size_t split_after_ = 0;
  bool race_check_ = false;
  bool profiled_recording_ = false;                            // this recording reset the queries and writes timestamps
  std::vector<std::function<void(VkCommandBuffer)>> pending_;  // race checking: since the last barrier
  std::string dead_;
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
