#include "engine/stream.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>

#include "core/error.h"
#include "engine/fault_injection.h"
#include "engine/vk_check.h"

namespace kp {

Stream::Stream(VkDevice device, VkQueue queue, const DeviceInfo& info, const KernelCache& kernels)
    : device_(device), queue_(queue), info_(info), kernels_(kernels) {
  VkCommandPoolCreateInfo pci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pci.flags = VK_COMMAND_POOL_CREATE_TRANSIENT_BIT;
  pci.queueFamilyIndex = info.compute_queue_family;
  vk_check(vkCreateCommandPool(device_, &pci, nullptr, &pool_), "vkCreateCommandPool");
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = pool_;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  vk_check(vkAllocateCommandBuffers(device_, &ai, &cmd_), "vkAllocateCommandBuffers");
  VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  vk_check(vkCreateFence(device_, &fci, nullptr, &fence_), "vkCreateFence");
  if (info.timestamps) {
    query_capacity_ = 8192;
    VkQueryPoolCreateInfo qci{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qci.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qci.queryCount = query_capacity_;
    vk_check(vkCreateQueryPool(device_, &qci, nullptr, &queries_), "vkCreateQueryPool");
  }
  if (const char* t = std::getenv("KEYPOSE_GPU_TIMEOUT_S"); t && *t) timeout_s_ = std::atof(t);
}

Stream::~Stream() {
  try {
    if (dead_.empty()) submit_and_wait();
  } catch (...) {
    // Destruction must not throw; the device is being torn down anyway.
  }
  // After a fault the GPU may still hold the command buffer and the fence: wait before freeing.
  vkDeviceWaitIdle(device_);
  if (queries_) vkDestroyQueryPool(device_, queries_, nullptr);
  vkDestroyFence(device_, fence_, nullptr);
  vkDestroyCommandPool(device_, pool_, nullptr);
}

void Stream::require_alive() const {
  if (!dead_.empty())
    throw Error(detail::concat("the Vulkan device is unusable since an earlier fault (", dead_,
                               "); nothing more can run on it in this process: restart it"));
}

void Stream::fail(const std::string& what) {
  dead_ = what;
  throw Error(what);
}

void Stream::begin_if_needed() {
  require_alive();
  if (recording_) return;
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  vk_check(vkBeginCommandBuffer(cmd_, &bi), "vkBeginCommandBuffer");
  recording_ = true;
  profile_labels_.clear();
  if (queries_ && profiling_) {  // the queries this recording can use, only when profiling
    vkCmdResetQueryPool(cmd_, queries_, 0, query_capacity_);
    vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, queries_, 0);
  }
  profiled_recording_ = profiling_;
}

void Stream::set_profiling(bool on) {
  profiling_ = on && info_.timestamps;
  if (profiling_ && recording_ && !profiled_recording_) {  // switched on mid-recording: start the queries now
    flush_reversed();
    vkCmdResetQueryPool(cmd_, queries_, 0, query_capacity_);
    vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, queries_, 0);
    profile_labels_.clear();
    profiled_recording_ = true;
  }
}

void Stream::record(std::function<void(VkCommandBuffer)> command) {
  if (race_check_)
    pending_.push_back(std::move(command));
  else
    command(cmd_);
}

void Stream::flush_reversed() {
  for (auto it = pending_.rbegin(); it != pending_.rend(); ++it) (*it)(cmd_);
  pending_.clear();
}

void Stream::check_addresses(const void* push, std::uint32_t push_bytes, std::span<const Access> accesses,
                             std::string_view label) const {
  // Push-constant structs hold addresses as 8-byte-aligned 64-bit members.
  for (std::uint32_t at = 0; at + 8 <= push_bytes; at += 8) {
    std::uint64_t word;
    std::memcpy(&word, static_cast<const char*>(push) + at, 8);
    const std::uint64_t owner = word ? ledger_->owner(word) : 0;
    if (!owner) continue;
    bool declared = false;
    for (const auto& a : accesses) declared = declared || a.storage->id() == owner;
    KP_REQUIRE(declared, scope().empty() ? "" : scope() + "/", label, ": the push constants (bytes ", at, "-", at + 7,
               ") hold the address of a tensor the launch does not declare in its accesses (storage ", owner,
               "); the barrier tracking cannot order it. Add it to the launch's Accesses (read or write)");
  }
}

void Stream::barrier() {
  flush_reversed();
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT |
                     VK_ACCESS_TRANSFER_WRITE_BIT;
  const VkPipelineStageFlags stages = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
  vkCmdPipelineBarrier(cmd_, stages, stages, 0, 1, &mb, 0, nullptr, 0, nullptr);
  written_.clear();
  read_.clear();
}

void Stream::track(std::span<const Access> accesses) {
  if (split_after_ && recorded_ >= split_after_) {  // a submit boundary orders everything before it
    submit_and_wait();
    begin_if_needed();
  }
  bool hazard = false;
  for (auto& a : accesses) {
    const auto id = a.storage->id();
    if (written_.count(id) || (a.write && read_.count(id))) hazard = true;
  }
  if (hazard) barrier();
  for (auto& a : accesses) {
    const auto id = a.storage->id();
    (a.write ? written_ : read_).insert(id);
    if (a.storage->reusable_in_recording())
      ledger_->use(id);
    else if (keep_ids_.insert(id).second)
      keep_.push_back(a.storage);
  }
}

std::string Stream::scope() const {
  std::string full;
  for (const auto& s : scopes_) full += (full.empty() ? "" : "/") + s;
  return full;
}

void Stream::after_command(std::string_view label) {
  ++recorded_;
  if (!profiling_) return;
  const auto q = static_cast<std::uint32_t>(profile_labels_.size() + 1);
  if (q >= query_capacity_ || !profiled_recording_) return;  // more commands than queries: unprofiled
  barrier();
  vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, queries_, q);
  std::string full;
  for (const auto& s : scopes_) full += s + "/";
  profile_labels_.push_back(full + std::string(label));
}

void Stream::dispatch(const Kernel& kernel, const void* push, std::uint32_t push_bytes,
                      std::array<std::uint32_t, 3> groups, std::span<const Access> accesses, std::string_view label) {
  KP_REQUIRE(push_bytes <= kPushConstantBytes && push_bytes % 4 == 0, label, ": push constants of ", push_bytes,
             " bytes (at most ", kPushConstantBytes, ", a multiple of 4)");
  for (int i = 0; i < 3; ++i)
    KP_REQUIRE(groups[i] <= info_.max_workgroup_count[i], label, ": ", groups[i], " workgroups in dimension ", i,
               " exceed the device limit ", info_.max_workgroup_count[i]);
  if (groups[0] == 0 || groups[1] == 0 || groups[2] == 0) return;  // empty tensor: nothing to do
  begin_if_needed();
  if (race_check_) check_addresses(push, push_bytes, accesses, label);
  track(accesses);
  std::array<std::uint8_t, kPushConstantBytes> bytes{};
  if (push_bytes) std::memcpy(bytes.data(), push, push_bytes);
  record([pipeline = kernel.pipeline, layout = kernels_.layout(), bytes, push_bytes, groups](VkCommandBuffer cmd) {
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline);
    if (push_bytes) vkCmdPushConstants(cmd, layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes, bytes.data());
    vkCmdDispatch(cmd, groups[0], groups[1], groups[2]);
  });
  after_command(label);
}

void Stream::copy(const std::shared_ptr<Storage>& src, VkDeviceSize src_offset, const std::shared_ptr<Storage>& dst,
                  VkDeviceSize dst_offset, VkDeviceSize bytes) {
  if (bytes == 0) return;
  begin_if_needed();
  const Access acc[] = {{src, false}, {dst, true}};
  track(acc);
  const VkBufferCopy region{src->offset() + src_offset, dst->offset() + dst_offset, bytes};
  record([from = src->buffer(), to = dst->buffer(), region](VkCommandBuffer cmd) {
    vkCmdCopyBuffer(cmd, from, to, 1, &region);
  });
  after_command("copy");
}

void Stream::copy(const std::shared_ptr<Storage>& src, const std::shared_ptr<Storage>& dst,
                  std::vector<VkBufferCopy> regions) {
  if (regions.empty()) return;
  begin_if_needed();
  const Access acc[] = {{src, false}, {dst, true}};
  track(acc);
  for (VkBufferCopy& r : regions) {
    r.srcOffset += src->offset();
    r.dstOffset += dst->offset();
  }
  record([from = src->buffer(), to = dst->buffer(), regions = std::move(regions)](VkCommandBuffer cmd) {
    vkCmdCopyBuffer(cmd, from, to, static_cast<std::uint32_t>(regions.size()), regions.data());
  });
  after_command("copy");
}

void Stream::fill(const std::shared_ptr<Storage>& dst, VkDeviceSize offset, VkDeviceSize bytes, std::uint32_t pattern) {
  if (bytes == 0) return;
  KP_REQUIRE(bytes % 4 == 0 && offset % 4 == 0, "fill: offset and size must be multiples of 4 bytes");
  begin_if_needed();
  const Access acc[] = {{dst, true}};
  track(acc);
  record([to = dst->buffer(), at = dst->offset() + offset, bytes, pattern](VkCommandBuffer cmd) {
    vkCmdFillBuffer(cmd, to, at, bytes, pattern);
  });
  after_command("fill");
}

bool Stream::references(const Storage& s) const { return keep_ids_.count(s.id()) > 0 || ledger_->busy(s.id()); }

double Stream::last_device_ms() const {
  if (last_profile_.empty()) return last_submit_ms_;
  double ms = 0;
  for (const auto& t : last_profile_) ms += t.ms;
  return ms;
}

void Stream::adopt(const Storage& s) {
  // Counting it as written since the last barrier puts a barrier before its first command.
  if (ledger_->adopt(s.id(), s.allocation())) written_.insert(s.id());
}

VkResult Stream::wait_for_fence() {
  // In slices, counting the time a slice took only up to its length: a process stopped (Ctrl-Z,
  // SIGSTOP) and continued later must not read its pause as a hung device (lavapipe's threads
  // stop with it, so its work is not done when the wait resumes, past its deadline).
  const double slice_s = std::min(1.0, timeout_s_ / 10);
  double waited_s = 0;
  for (;;) {
    const auto t0 = std::chrono::steady_clock::now();
    const VkResult r = vkWaitForFences(device_, 1, &fence_, VK_TRUE, static_cast<std::uint64_t>(slice_s * 1e9));
    if (r != VK_TIMEOUT) return r;
    waited_s += std::min(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), slice_s);
    if (waited_s >= timeout_s_) return r;
  }
}

void Stream::submit_and_wait() {
  if (!recording_) return;
  require_alive();
  flush_reversed();
  // The fence makes the device's writes available, not visible to the host: this barrier does.
  VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  to_host.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &to_host, 0, nullptr, 0, nullptr);
  recording_ = false;
  vk_check(vkEndCommandBuffer(cmd_), "vkEndCommandBuffer");
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd_;
  const auto t0 = std::chrono::steady_clock::now();
  auto cleanup = [&] {
    keep_.clear();
    keep_ids_.clear();
    ledger_->clear();
    written_.clear();
    read_.clear();
    recorded_ = 0;
    vkResetCommandPool(device_, pool_, 0);
  };
  VkResult r = injected_result("vkQueueSubmit");
  if (r == VK_SUCCESS) r = vkQueueSubmit(queue_, 1, &si, fence_);
  ++submits_;
  if (r == VK_ERROR_DEVICE_LOST)
    fail(
        detail::concat("the GPU was lost (vkQueueSubmit: VK_ERROR_DEVICE_LOST): a driver reset, a watchdog that "
                       "ended a long submit, or a hardware fault"));
  if (r != VK_SUCCESS) {  // not submitted: the command buffer is free again
    cleanup();
    vk_check(r, "vkQueueSubmit");
  }
  r = injected_result("vkWaitForFences");
  if (r == VK_SUCCESS) r = wait_for_fence();
  // Either way the GPU may still be running the command buffer: it, its fence and what it uses
  // stay as they are (dead: never reused, never released) until teardown waits for the device.
  if (r == VK_TIMEOUT)
    fail(detail::concat("the device did not finish the submitted work within ", timeout_s_,
                        " s (VK_TIMEOUT; KEYPOSE_GPU_TIMEOUT_S sets the limit): the GPU may be hung or the step too "
                        "large for it"));
  if (r == VK_ERROR_DEVICE_LOST)
    fail(
        detail::concat("the GPU was lost while running the submitted work (vkWaitForFences: VK_ERROR_DEVICE_LOST): "
                       "a driver reset, a watchdog that ended a long submit, or a hardware fault"));
  if (r != VK_SUCCESS) fail(detail::concat("vkWaitForFences failed: ", vk_result_name(r)));
  last_submit_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  vkResetFences(device_, 1, &fence_);
  if (budget_ms_ > 0 && recorded_ > 0 && last_submit_ms_ > budget_ms_) {
    const double per_command = last_submit_ms_ / static_cast<double>(recorded_);
    split_after_ = std::max<std::size_t>(1, static_cast<std::size_t>(0.8 * budget_ms_ / per_command));
  }

  last_profile_.clear();
  if (queries_ && profiled_recording_ && !profile_labels_.empty()) {
    const auto n = static_cast<std::uint32_t>(profile_labels_.size() + 1);
    std::vector<std::uint64_t> ticks(n);
    vk_check(vkGetQueryPoolResults(device_, queries_, 0, n, n * sizeof(std::uint64_t), ticks.data(),
                                   sizeof(std::uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
             "vkGetQueryPoolResults");
    // Only timestampValidBits of a tick are meaningful (36 on some GPUs): differences modulo that.
    const std::uint64_t mask = info_.timestamp_bits >= 64 ? ~0ull : (1ull << info_.timestamp_bits) - 1;
    for (std::uint32_t i = 1; i < n; ++i)
      last_profile_.push_back(
          {profile_labels_[i - 1], ((ticks[i] - ticks[i - 1]) & mask) * info_.timestamp_period_ns * 1e-6});
  }
  cleanup();
}

}  // namespace kp
