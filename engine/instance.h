// The Vulkan instance (shared by device listing and Context creation) and per-device description.
#pragma once

#include <vulkan/vulkan.h>

#include "engine/device_info.h"

namespace kp {

// Creates a Vulkan 1.2 instance; throws kp::Error explaining how to get a driver when the loader
// finds none (for example VK_ICD_FILENAMES pointing at nothing).
VkInstance create_instance();

// All physical devices of the instance; throws kp::Error when there are none.
std::vector<VkPhysicalDevice> physical_devices(VkInstance instance);

DeviceInfo describe_device(VkPhysicalDevice pd, std::uint32_t index);

}  // namespace kp
