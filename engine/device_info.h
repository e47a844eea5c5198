// What the engine knows about a Vulkan physical device: enough to choose one and to respect its
// limits. list_devices() enumerates without creating a logical device.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace kp {

struct DeviceInfo {
  std::uint32_t index = 0;
  std::string name;
  std::string type;  // "discrete GPU", "integrated GPU", "virtual GPU", "CPU", "other"
  bool discrete = false;
  std::string api_version;  // "1.3.230"
  std::string driver;       // driver name and info when the driver reports them
  std::uint32_t vendor_id = 0, device_id = 0;
  std::uint64_t device_local_bytes = 0;  // size of the largest device-local heap
  std::uint64_t max_storage_buffer_range = 0;
  std::uint64_t max_allocation_bytes = 0;
  std::uint32_t max_push_constants = 0;
  std::uint32_t max_workgroup_invocations = 0;
  std::uint32_t max_workgroup_count[3] = {0, 0, 0};
  std::uint32_t max_shared_memory = 0;
  std::uint32_t subgroup_size = 0;
  bool subgroup_shuffle = false;     // compute shaders may use subgroupShuffle
  bool timestamps = false;           // compute queue supports timestamp queries
  double timestamp_period_ns = 0;    // ns per timestamp tick
  std::uint32_t timestamp_bits = 0;  // timestampValidBits of the compute queue
  std::uint32_t max_workgroup_size[3] = {0, 0, 0};
  std::uint32_t driver_version = 0;
  std::string pipeline_cache_uuid;  // hex: pipeline caches and tuning files are only valid for it
  bool float16 = false;             // shaderFloat16 + storageBuffer16BitAccess
  bool int64 = false;               // shaderInt64 (enabled when present: 64-bit paired loads)
  bool cooperative_matrix = false;  // VK_KHR_cooperative_matrix or VK_NV_cooperative_matrix
  std::uint32_t compute_queue_family = 0;
  bool compute_only_queue = false;  // the family has no graphics (no display watchdog on it)
  bool supported = false;           // usable by this engine
  std::string unsupported_reason;   // why not, when !supported
};

// Enumerates the Vulkan devices. Throws kp::Error with a fix when there is no Vulkan loader
// driver at all.
std::vector<DeviceInfo> list_devices();

// The device the engine picks: `selector` (an index or a case-insensitive name substring) if not
// empty, else $KEYPOSE_DEVICE if set, else the first supported discrete GPU, else the first
// supported device. Throws kp::Error naming the selector and the devices seen when none matches.
// local_rank (one of several processes on this machine, data-parallel): the default is the
// local_rank-th supported discrete GPU, round robin; without one, all share the first device.
const DeviceInfo& choose_device(const std::vector<DeviceInfo>& devices, const std::string& selector,
                                int local_rank = 0);

}  // namespace kp
