#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>

#include "core/error.h"
#include "engine/instance.h"
#include "engine/vk_check.h"

namespace kp {

namespace {

const char* kNoDriverFix =
    "Install a Vulkan driver: `apt-get install mesa-vulkan-drivers` gives the CPU device lavapipe; "
    "a GPU needs its vendor's driver. If VK_ICD_FILENAMES or VK_DRIVER_FILES is set, check that it "
    "points at an existing ICD json";

std::string version_string(std::uint32_t v) {
  return detail::concat(VK_API_VERSION_MAJOR(v), ".", VK_API_VERSION_MINOR(v), ".", VK_API_VERSION_PATCH(v));
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool has_extension(VkPhysicalDevice pd, const char* name) {
  std::uint32_t n = 0;
  vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, nullptr);
  std::vector<VkExtensionProperties> ext(n);
  vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, ext.data());
  for (auto& e : ext)
    if (std::strcmp(e.extensionName, name) == 0) return true;
  return false;
}

}  // namespace

VkInstance create_instance() {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "keypose";
  app.pEngineName = "keypose-engine";
  app.apiVersion = VK_API_VERSION_1_2;
  VkInstanceCreateInfo ici{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ici.pApplicationInfo = &app;
  VkInstance instance = VK_NULL_HANDLE;
  VkResult r = vkCreateInstance(&ici, nullptr, &instance);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER)
    throw Error(detail::concat("no Vulkan device: the Vulkan loader found no driver (", vk_result_name(r), "). ",
                               kNoDriverFix));
  vk_check(r, "vkCreateInstance");
  return instance;
}

std::vector<VkPhysicalDevice> physical_devices(VkInstance instance) {
  std::uint32_t n = 0;
  VkResult r = vkEnumeratePhysicalDevices(instance, &n, nullptr);
  if (r != VK_SUCCESS && r != VK_INCOMPLETE) vk_check(r, "vkEnumeratePhysicalDevices");
  if (n == 0)
    throw Error(detail::concat("no Vulkan device: the Vulkan loader lists no physical device. ", kNoDriverFix));
  std::vector<VkPhysicalDevice> pds(n);
  vkEnumeratePhysicalDevices(instance, &n, pds.data());
  return pds;
}

DeviceInfo describe_device(VkPhysicalDevice pd, std::uint32_t index) {
  DeviceInfo d;
  d.index = index;

  // The 1.2 driver properties only where the device is 1.2 (chaining them on a 1.1 device is
  // invalid); the 1.1 structures are core in the instance's 1.2.
  VkPhysicalDeviceProperties base;
  vkGetPhysicalDeviceProperties(pd, &base);
  VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  VkPhysicalDeviceSubgroupProperties subgroup{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  if (base.apiVersion >= VK_API_VERSION_1_2) subgroup.pNext = &driver;
  VkPhysicalDeviceMaintenance3Properties m3{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES};
  m3.pNext = &subgroup;
  VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  props.pNext = &m3;
  vkGetPhysicalDeviceProperties2(pd, &props);
  const auto& p = props.properties;

  d.name = p.deviceName;
  switch (p.deviceType) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
      d.type = "discrete GPU";
      break;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
      d.type = "integrated GPU";
      break;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
      d.type = "virtual GPU";
      break;
    case VK_PHYSICAL_DEVICE_TYPE_CPU:
      d.type = "CPU";
      break;
    default:
      d.type = "other";
      break;
  }
  d.discrete = p.deviceType == VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU;
  d.api_version = version_string(p.apiVersion);
  d.driver = driver.driverName[0] ? detail::concat(driver.driverName, " ", driver.driverInfo) : "";
  d.vendor_id = p.vendorID;
  d.device_id = p.deviceID;
  d.max_storage_buffer_range = p.limits.maxStorageBufferRange;
  d.max_allocation_bytes = m3.maxMemoryAllocationSize;
  d.max_push_constants = p.limits.maxPushConstantsSize;
  d.max_workgroup_invocations = p.limits.maxComputeWorkGroupInvocations;
  for (int i = 0; i < 3; ++i) d.max_workgroup_count[i] = p.limits.maxComputeWorkGroupCount[i];
  d.max_shared_memory = p.limits.maxComputeSharedMemorySize;
  d.subgroup_size = subgroup.subgroupSize;
  d.subgroup_shuffle = (subgroup.supportedOperations & VK_SUBGROUP_FEATURE_SHUFFLE_BIT) &&
                       (subgroup.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT);
  d.timestamp_period_ns = p.limits.timestampPeriod;
  for (int i = 0; i < 3; ++i) d.max_workgroup_size[i] = p.limits.maxComputeWorkGroupSize[i];
  d.driver_version = p.driverVersion;
  for (std::uint8_t b : p.pipelineCacheUUID) d.pipeline_cache_uuid += detail::concat(std::hex, (b >> 4) & 15, b & 15);

  VkPhysicalDeviceMemoryProperties mem;
  vkGetPhysicalDeviceMemoryProperties(pd, &mem);
  for (std::uint32_t h = 0; h < mem.memoryHeapCount; ++h)
    if (mem.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
      d.device_local_bytes = std::max<std::uint64_t>(d.device_local_bytes, mem.memoryHeaps[h].size);

  std::uint32_t nq = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &nq, nullptr);
  std::vector<VkQueueFamilyProperties> qf(nq);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &nq, qf.data());
  // A compute-only family (AMD's and NVIDIA's async compute queues) where there is one with
  // timestamps: the graphics queue is where display watchdogs end long submits. Else the first
  // family that computes (lavapipe has one for everything).
  int chosen = -1;
  for (std::uint32_t i = 0; i < nq; ++i) {
    const bool compute = qf[i].queueFlags & VK_QUEUE_COMPUTE_BIT;
    if (!compute) continue;
    const bool compute_only = !(qf[i].queueFlags & VK_QUEUE_GRAPHICS_BIT) && qf[i].timestampValidBits > 0;
    if (chosen < 0 || compute_only) chosen = static_cast<int>(i);
    if (compute_only) break;
  }
  const bool have_compute = chosen >= 0;
  if (have_compute) {
    d.compute_queue_family = static_cast<std::uint32_t>(chosen);
    d.compute_only_queue = !(qf[d.compute_queue_family].queueFlags & VK_QUEUE_GRAPHICS_BIT);
    d.timestamp_bits = qf[d.compute_queue_family].timestampValidBits;
    d.timestamps = d.timestamp_bits > 0 && p.limits.timestampPeriod > 0;
  }

  VkPhysicalDevice16BitStorageFeatures s16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES};
  VkPhysicalDeviceVulkan12Features f12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
  f12.pNext = &s16;
  VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  f2.pNext = &f12;
  if (p.apiVersion >= VK_API_VERSION_1_2) vkGetPhysicalDeviceFeatures2(pd, &f2);
  d.float16 = f12.shaderFloat16 && s16.storageBuffer16BitAccess;
  d.int64 = f2.features.shaderInt64 == VK_TRUE;
  d.cooperative_matrix =
      has_extension(pd, "VK_KHR_cooperative_matrix") || has_extension(pd, "VK_NV_cooperative_matrix");

  if (p.apiVersion < VK_API_VERSION_1_2) {
    d.unsupported_reason = "needs Vulkan 1.2, device offers " + d.api_version;
  } else if (!have_compute) {
    d.unsupported_reason = "no compute queue";
  } else if (!f12.bufferDeviceAddress) {
    d.unsupported_reason = "no bufferDeviceAddress feature";
  } else if (d.max_push_constants < 128) {
    d.unsupported_reason = "maxPushConstantsSize below 128 bytes";
  } else if (d.max_workgroup_size[0] < 256 || d.max_workgroup_invocations < 256) {
    // Elementwise kernels run 256-wide workgroups (ops::kLocal); the spec guarantees 128.
    d.unsupported_reason = "maxComputeWorkGroupSize[0] or maxComputeWorkGroupInvocations below 256";
  } else {
    d.supported = true;
  }
  return d;
}

std::vector<DeviceInfo> list_devices() {
  VkInstance instance = create_instance();
  std::vector<DeviceInfo> out;
  try {
    auto pds = physical_devices(instance);
    for (std::uint32_t i = 0; i < pds.size(); ++i) out.push_back(describe_device(pds[i], i));
  } catch (...) {
    vkDestroyInstance(instance, nullptr);
    throw;
  }
  vkDestroyInstance(instance, nullptr);
  return out;
}

const DeviceInfo& choose_device(const std::vector<DeviceInfo>& devices, const std::string& selector_arg,
                                int local_rank) {
  std::string selector = selector_arg;
  std::string source = "--device";
  if (selector.empty()) {
    if (const char* env = std::getenv("KEYPOSE_DEVICE"); env && *env) {
      selector = env;
      source = "KEYPOSE_DEVICE";
    }
  }
  auto seen = [&] {
    std::string s;
    for (auto& d : devices)
      s += detail::concat("\n  ", d.index, ": ", d.name,
                          d.supported ? "" : " (unsupported: " + d.unsupported_reason + ")");
    return s;
  };
  if (!selector.empty()) {
    const DeviceInfo* match = nullptr;
    bool numeric = std::all_of(selector.begin(), selector.end(), [](unsigned char c) { return std::isdigit(c); });
    if (numeric) {
      unsigned long idx = std::stoul(selector);
      if (idx < devices.size()) match = &devices[idx];
    } else {
      for (auto& d : devices)
        if (lower(d.name).find(lower(selector)) != std::string::npos) {
          match = &d;
          break;
        }
    }
    KP_REQUIRE(match, source, "=", selector, " matches no Vulkan device; give an index or part of a name of:", seen());
    KP_REQUIRE(match->supported, source, "=", selector, " picks '", match->name,
               "', which this engine cannot use: ", match->unsupported_reason);
    return *match;
  }
  std::vector<const DeviceInfo*> gpus;
  for (auto& d : devices)
    if (d.supported && d.discrete) gpus.push_back(&d);
  if (!gpus.empty()) return *gpus[static_cast<std::size_t>(std::max(0, local_rank)) % gpus.size()];
  for (auto& d : devices)
    if (d.supported) return d;
  throw Error(detail::concat("no usable Vulkan device among:", seen()));
}

}  // namespace kp
