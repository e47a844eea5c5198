// Turning VkResult codes into kp::Error with a readable name.
#pragma once

#include <vulkan/vulkan.h>

#include "core/error.h"

namespace kp {

const char* vk_result_name(VkResult r);

// Throws kp::Error("<what>: VK_ERROR_...") unless r is VK_SUCCESS.
void vk_check(VkResult r, const char* what);

}  // namespace kp
