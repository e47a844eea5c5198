#include "engine/vk_check.h"

namespace kp {

const char* vk_result_name(VkResult r) {
  switch (r) {
#define KP_CASE(x) \
  case x:          \
    return #x;
    KP_CASE(VK_SUCCESS)
    KP_CASE(VK_NOT_READY)
    KP_CASE(VK_TIMEOUT)
    KP_CASE(VK_INCOMPLETE)
    KP_CASE(VK_ERROR_OUT_OF_HOST_MEMORY)
    KP_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    KP_CASE(VK_ERROR_INITIALIZATION_FAILED)
    KP_CASE(VK_ERROR_DEVICE_LOST)
    KP_CASE(VK_ERROR_MEMORY_MAP_FAILED)
    KP_CASE(VK_ERROR_LAYER_NOT_PRESENT)
    KP_CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
    KP_CASE(VK_ERROR_FEATURE_NOT_PRESENT)
    KP_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
    KP_CASE(VK_ERROR_TOO_MANY_OBJECTS)
    KP_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED)
    KP_CASE(VK_ERROR_FRAGMENTED_POOL)
    KP_CASE(VK_ERROR_OUT_OF_POOL_MEMORY)
    KP_CASE(VK_ERROR_INVALID_SHADER_NV)
    KP_CASE(VK_ERROR_UNKNOWN)
#undef KP_CASE
    default:
      return "VK_ERROR (unlisted code)";
  }
}

void vk_check(VkResult r, const char* what) {
  if (r == VK_SUCCESS) return;
  throw Error(detail::concat(what, " failed: ", vk_result_name(r), " (", static_cast<int>(r), ")"));
}

}  // namespace kp
