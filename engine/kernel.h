// Compute pipelines built from the embedded SPIR-V, one per (shader, local size, specialization
// constants), created on first use and kept for the Context's life. All kernels share one
// pipeline layout: no descriptor sets, 128 bytes of push constants holding buffer device
// addresses and scalars.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <cstdint>
#include <initializer_list>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

namespace kp {

constexpr std::uint32_t kPushConstantBytes = 128;

// Specialization constant ids 0, 1, 2 are the local size; kernel-specific constants start at 3.
constexpr std::uint32_t kFirstSpecId = 3;

struct Kernel {
  VkPipeline pipeline = VK_NULL_HANDLE;
  std::string name;
  std::array<std::uint32_t, 3> local{1, 1, 1};
};

class KernelCache {
 public:
  KernelCache(VkDevice device, VkPipelineCache cache);
  ~KernelCache();
  const Kernel& get(std::string_view shader, std::array<std::uint32_t, 3> local,
                    std::initializer_list<std::int32_t> spec);
  VkPipelineLayout layout() const { return layout_; }
  std::size_t size() const { return kernels_.size(); }

 private:
  VkDevice device_;
  VkPipelineCache cache_;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  std::map<std::string, std::unique_ptr<Kernel>> kernels_;
  std::mutex mutex_;
};

// The shaders this process has built a pipeline for, sorted (every dispatch builds or reuses one):
// what the test suite's shader check reads to find a kernel no test runs.
std::vector<std::string> shaders_used();

}  // namespace kp
