// A test hook at the engine's Vulkan-call boundary, for the faults a real GPU gives and lavapipe
// never does: KEYPOSE_INJECT_VK="vkQueueSubmit=VK_ERROR_DEVICE_LOST@5" makes the 5th call of
// vkQueueSubmit in this process return VK_ERROR_DEVICE_LOST without calling the driver;
// "...@5+" every call from the 5th on. Several entries separated by commas. The calls hooked:
// vkQueueSubmit, vkWaitForFences, vkAllocateMemory. Results by name: VK_ERROR_DEVICE_LOST,
// VK_TIMEOUT, VK_ERROR_OUT_OF_DEVICE_MEMORY, VK_ERROR_OUT_OF_HOST_MEMORY.
#pragma once

#include <vulkan/vulkan.h>

namespace kp {

// VK_SUCCESS unless an injection is due for this call of `call` (which it counts).
VkResult injected_result(const char* call);

}  // namespace kp
