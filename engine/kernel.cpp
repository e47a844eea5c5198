#include "engine/kernel.h"

#include <set>

#include "core/error.h"
#include "engine/shader_registry.h"
#include "engine/vk_check.h"

namespace kp {

namespace {
std::mutex used_mutex;
std::set<std::string>& used() {
  static std::set<std::string> s;
  return s;
}
}  // namespace

std::vector<std::string> shaders_used() {
  std::lock_guard lock(used_mutex);
  return {used().begin(), used().end()};
}

KernelCache::KernelCache(VkDevice device, VkPipelineCache cache) : device_(device), cache_(cache) {
  VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, kPushConstantBytes};
  VkPipelineLayoutCreateInfo ci{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  ci.pushConstantRangeCount = 1;
  ci.pPushConstantRanges = &range;
  vk_check(vkCreatePipelineLayout(device_, &ci, nullptr, &layout_), "vkCreatePipelineLayout");
}

KernelCache::~KernelCache() {
  for (auto& [key, k] : kernels_) vkDestroyPipeline(device_, k->pipeline, nullptr);
  vkDestroyPipelineLayout(device_, layout_, nullptr);
}

const Kernel& KernelCache::get(std::string_view shader, std::array<std::uint32_t, 3> local,
                               std::initializer_list<std::int32_t> spec) {
  std::string key = detail::concat(shader, "|", local[0], ",", local[1], ",", local[2]);
  for (auto v : spec) key += detail::concat(",", v);
  std::lock_guard lock(mutex_);
  if (auto it = kernels_.find(key); it != kernels_.end()) return *it->second;

  const shaders::ShaderBlob* blob = nullptr;
  for (auto& b : shaders::all())
    if (b.name == shader) blob = &b;
  KP_REQUIRE(blob, "no embedded shader named '", shader, "' (is shaders/", shader, ".comp in shaders/CMakeLists.txt?)");

  VkShaderModuleCreateInfo smci{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  smci.codeSize = blob->count * sizeof(std::uint32_t);
  smci.pCode = blob->words;
  VkShaderModule module;
  vk_check(vkCreateShaderModule(device_, &smci, nullptr, &module), "vkCreateShaderModule");

  std::vector<std::int32_t> values = {static_cast<std::int32_t>(local[0]), static_cast<std::int32_t>(local[1]),
                                      static_cast<std::int32_t>(local[2])};
  values.insert(values.end(), spec.begin(), spec.end());
  std::vector<VkSpecializationMapEntry> entries(values.size());
  for (std::uint32_t i = 0; i < values.size(); ++i) entries[i] = {i, i * 4u, 4};
  VkSpecializationInfo si{static_cast<std::uint32_t>(entries.size()), entries.data(), values.size() * 4, values.data()};

  VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  ci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  ci.stage.module = module;
  ci.stage.pName = "main";
  ci.stage.pSpecializationInfo = &si;
  ci.layout = layout_;
  auto k = std::make_unique<Kernel>();
  k->name = std::string(shader);
  k->local = local;
  VkResult r = vkCreateComputePipelines(device_, cache_, 1, &ci, nullptr, &k->pipeline);
  vkDestroyShaderModule(device_, module, nullptr);
  vk_check(r, detail::concat("creating the pipeline for shader '", shader, "'").c_str());
  {
    std::lock_guard used_lock(used_mutex);
    used().insert(k->name);
  }
  auto& ref = *k;
  kernels_.emplace(std::move(key), std::move(k));
  return ref;
}

}  // namespace kp
