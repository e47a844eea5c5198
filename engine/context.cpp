#include "engine/context.h"

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "engine/instance.h"
#include "engine/vk_check.h"

namespace kp {

namespace {

constexpr VkDeviceSize kBlockBytes = 64ull << 20;
constexpr VkDeviceSize kAlignment = 256;

// The memory type for tensors: device-local in the largest device-local heap. On a discrete GPU
// we avoid host-visible (BAR) types; elsewhere (lavapipe, integrated) host-visible lets uploads
// and downloads skip the staging copy.
std::uint32_t pick_memory_type(const VkPhysicalDeviceMemoryProperties& mem, std::uint32_t allowed, bool want_host,
                               bool for_staging) {
  int best = -1;
  int best_score = -1;
  for (std::uint32_t i = 0; i < mem.memoryTypeCount; ++i) {
    if (!(allowed & (1u << i))) continue;
    const auto f = mem.memoryTypes[i].propertyFlags;
    const bool host = (f & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT) && (f & VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
    const bool local = f & VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
    const double heap_gib = static_cast<double>(mem.memoryHeaps[mem.memoryTypes[i].heapIndex].size) / (1 << 30);
    int score;
    if (for_staging) {
      if (!host) continue;
      // Host memory proper, not a small device-local window (a discrete GPU's BAR heap).
      score = 10 + ((f & VK_MEMORY_PROPERTY_HOST_CACHED_BIT) ? 5 : 0) + (local ? 0 : 2);
    } else {
      if (!local) continue;
      score = static_cast<int>(heap_gib * 4) + (host == want_host ? 1 : 0);
    }
    if (score > best_score) {
      best_score = score;
      best = static_cast<int>(i);
    }
  }
  KP_REQUIRE(best >= 0, "the device offers no ", for_staging ? "host-visible" : "device-local",
             " memory type usable for storage buffers");
  return static_cast<std::uint32_t>(best);
}

std::string cache_dir() {
  if (const char* x = std::getenv("KEYPOSE_CACHE_DIR"); x && *x) return x;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/keypose";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/keypose";
  return "";
}

bool env_on(const char* name) {
  const char* v = std::getenv(name);
  return v && std::string(v) == "1";
}

}  // namespace

Context::Context(const ContextOptions& options) {
  poison_ = options.poison_new_tensors || env_on("KEYPOSE_POISON");
  instance_ = create_instance();
  try {
    auto pds = physical_devices(instance_);
    std::vector<DeviceInfo> infos;
    for (std::uint32_t i = 0; i < pds.size(); ++i) infos.push_back(describe_device(pds[i], i));
    info_ = choose_device(infos, options.device, options.local_rank);
    if (options.without_int64) info_.int64 = false;
    physical_ = pds[info_.index];

    float priority = 1.0f;
    VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    qci.queueFamilyIndex = info_.compute_queue_family;
    qci.queueCount = 1;
    qci.pQueuePriorities = &priority;
    VkPhysicalDeviceVulkan12Features f12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
    f12.bufferDeviceAddress = VK_TRUE;
    VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
    f2.features.shaderInt64 = info_.int64 ? VK_TRUE : VK_FALSE;  // for conv2d_wide
    f2.pNext = &f12;
    VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    dci.pNext = &f2;
    dci.queueCreateInfoCount = 1;
    dci.pQueueCreateInfos = &qci;
    vk_check(vkCreateDevice(physical_, &dci, nullptr, &device_), "vkCreateDevice");
    vkGetDeviceQueue(device_, info_.compute_queue_family, 0, &queue_);

    // Pipeline cache, persisted per device so a GPU driver's shader compiles happen once.
    std::vector<char> blob;
    if (auto dir = cache_dir(); !dir.empty()) {
      pipeline_cache_path_ = detail::concat(dir, "/pipelines-", std::hex, info_.vendor_id, "-", info_.device_id, "-",
                                            info_.driver_version, "-", info_.pipeline_cache_uuid, ".bin");
      std::ifstream in(pipeline_cache_path_, std::ios::binary);
      if (in) blob.assign(std::istreambuf_iterator<char>(in), {});
    }
    VkPipelineCacheCreateInfo pcci{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
    pcci.initialDataSize = blob.size();
    pcci.pInitialData = blob.empty() ? nullptr : blob.data();
    if (vkCreatePipelineCache(device_, &pcci, nullptr, &pipeline_cache_) != VK_SUCCESS) {
      pcci.initialDataSize = 0;  // a stale or foreign cache file: start empty
      pcci.pInitialData = nullptr;
      vk_check(vkCreatePipelineCache(device_, &pcci, nullptr, &pipeline_cache_), "vkCreatePipelineCache");
    }

    // Memory types allowed for our buffers, read off a probe buffer.
    VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    bci.size = 4096;
    bci.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT;
    VkBuffer probe;
    vk_check(vkCreateBuffer(device_, &bci, nullptr, &probe), "vkCreateBuffer");
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(device_, probe, &req);
    vkDestroyBuffer(device_, probe, nullptr);
    VkPhysicalDeviceMemoryProperties mem;
    vkGetPhysicalDeviceMemoryProperties(physical_, &mem);
    const std::uint32_t dev_type = pick_memory_type(mem, req.memoryTypeBits, !info_.discrete, false);
    const std::uint32_t stage_type = pick_memory_type(mem, req.memoryTypeBits, true, true);
    const auto host_flags = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
    const bool dev_host = (mem.memoryTypes[dev_type].propertyFlags & host_flags) == host_flags &&
                          !options.unmapped_device_memory && !env_on("KEYPOSE_DISCRETE_MEMORY");
    const VkDeviceSize max_alloc = info_.max_allocation_bytes ? info_.max_allocation_bytes : (1ull << 30);
    device_pool_ =
        std::make_shared<MemoryPool>("device", device_, dev_type, dev_host, kBlockBytes, max_alloc, kAlignment);
    staging_pool_ =
        std::make_shared<MemoryPool>("staging", device_, stage_type, true, kBlockBytes, max_alloc, kAlignment);

    kernels_ = std::make_unique<KernelCache>(device_, pipeline_cache_);
    const std::string dir = cache_dir();
    // The version names the kernel candidate set: a new set gets a fresh file, so choices made
    // among older candidates are not kept forever.
    tuning_ = std::make_unique<TuningCache>(
        dir.empty() ? ""
                    : detail::concat(dir, "/tuning-v2-", std::hex, info_.vendor_id, "-", info_.device_id, "-",
                                     info_.driver_version, "-", info_.pipeline_cache_uuid, ".txt"));
    stream_ = std::make_unique<Stream>(device_, queue_, info_, *kernels_);
    stream_->set_profiling(options.profile);
    stream_->set_race_check(options.race_check || env_on("KEYPOSE_RACE_CHECK"));
    // A GPU's submits stay within a watchdog's reach (Stream::set_submit_budget_ms); a CPU
    // device has no watchdog. KEYPOSE_SUBMIT_MS sets the budget (0: none).
    const char* budget = std::getenv("KEYPOSE_SUBMIT_MS");
    stream_->set_submit_budget_ms(budget && *budget ? std::atof(budget) : info_.type == "CPU" ? 0.0 : 1000.0);
  } catch (...) {
    stream_.reset();
    kernels_.reset();
    device_pool_.reset();
    staging_pool_.reset();
    if (pipeline_cache_) vkDestroyPipelineCache(device_, pipeline_cache_, nullptr);
    if (device_) vkDestroyDevice(device_, nullptr);
    vkDestroyInstance(instance_, nullptr);
    throw;
  }
}

Context::~Context() {
  stream_.reset();  // waits for recorded work
  if (device_) vkDeviceWaitIdle(device_);
  // Save the pipeline cache atomically: a partly written file must never be read back.
  if (!pipeline_cache_path_.empty()) {
    std::size_t size = 0;
    if (vkGetPipelineCacheData(device_, pipeline_cache_, &size, nullptr) == VK_SUCCESS && size > 0) {
      std::vector<char> data(size);
      if (vkGetPipelineCacheData(device_, pipeline_cache_, &size, data.data()) == VK_SUCCESS) {
        std::error_code ec;
        std::filesystem::create_directories(std::filesystem::path(pipeline_cache_path_).parent_path(), ec);
        try {
          write_atomically(pipeline_cache_path_,
                           [&](std::ostream& out) { out.write(data.data(), static_cast<std::streamsize>(size)); });
        } catch (const Error&) {
          // A cache that cannot be saved costs the next run its pipeline compiles, nothing more.
        }
      }
    }
  }
  kernels_.reset();
  // Tensors that outlive the Context keep their pools as bookkeeping only; the Vulkan objects go now.
  device_pool_->destroy_all();
  staging_pool_->destroy_all();
  vkDestroyPipelineCache(device_, pipeline_cache_, nullptr);
  vkDestroyDevice(device_, nullptr);
  vkDestroyInstance(instance_, nullptr);
}

std::shared_ptr<Storage> Context::new_storage(const std::shared_ptr<MemoryPool>& pool, std::size_t bytes, bool device) {
  stream_->require_alive();  // after a fault the GPU may still use what looks free
  auto make = [&] {
    return device ? std::make_shared<Storage>(pool, bytes, this, next_storage_id(), stream_->recording())
                  : std::make_shared<Storage>(pool, bytes, this, next_storage_id());
  };
  try {
    return make();
  } catch (const OutOfMemory&) {
    // Empty blocks of earlier shapes (eval batches, tuning) may be what fills the device: the
    // recorded work may still use freed memory, so it runs first, then the empty blocks go.
    flush();
    device_pool_->trim();
    staging_pool_->trim();
    return make();
  }
}

std::shared_ptr<Storage> Context::allocate(std::size_t bytes) {
  auto s = new_storage(device_pool_, bytes, true);
  stream_->adopt(*s);
  if (stream_->race_check()) stream_->live()->live(s->id(), s->address(), bytes);
  return s;
}

void Context::write(const std::shared_ptr<Storage>& dst, std::size_t offset, const void* src, std::size_t bytes) {
  KP_REQUIRE(offset + bytes <= dst->bytes(), "write of ", bytes, " bytes at offset ", offset, " overruns a storage of ",
             dst->bytes(), " bytes");
  if (bytes == 0) return;
  if (dst->mapped() && !stream_->references(*dst)) {
    std::memcpy(static_cast<char*>(dst->mapped()) + offset, src, bytes);
    return;
  }
  auto staging = new_storage(staging_pool_, bytes, false);
  std::memcpy(staging->mapped(), src, bytes);
  stream_->copy(staging, 0, dst, offset, bytes);
}

void Context::read(const std::shared_ptr<Storage>& src, std::size_t offset, void* dst, std::size_t bytes) {
  const Read one{src, offset, dst, bytes};
  read_all(std::span<const Read>(&one, 1));
}

void Context::read_all(std::span<const Read> reads) {
  for (const Read& r : reads)
    KP_REQUIRE(r.offset + r.bytes <= r.src->bytes(), "read of ", r.bytes, " bytes at offset ", r.offset,
               " overruns a storage of ", r.src->bytes(), " bytes");
  // Unmapped memory (a discrete GPU's): each copy out joins the recorded work, one submit for all.
  std::vector<std::shared_ptr<Storage>> staging(reads.size());
  for (std::size_t i = 0; i < reads.size(); ++i)
    if (reads[i].bytes > 0 && !reads[i].src->mapped()) {
      staging[i] = new_storage(staging_pool_, reads[i].bytes, false);
      stream_->copy(reads[i].src, reads[i].offset, staging[i], 0, reads[i].bytes);
    }
  flush();
  for (std::size_t i = 0; i < reads.size(); ++i) {
    const Read& r = reads[i];
    if (r.bytes == 0) continue;
    const void* from = staging[i] ? staging[i]->mapped() : static_cast<const char*>(r.src->mapped()) + r.offset;
    std::memcpy(r.dst, from, r.bytes);
  }
}

void Context::trim_memory() {
  flush();  // recorded commands may still use the memory of dead storages
  device_pool_->trim();
  staging_pool_->trim();
}

std::array<std::uint32_t, 3> Context::grid(std::uint64_t items) const {
  const std::uint64_t max_x = info_.max_workgroup_count[0];
  if (items <= max_x) return {static_cast<std::uint32_t>(items), 1, 1};
  const std::uint64_t y = (items + max_x - 1) / max_x;
  KP_REQUIRE(y <= info_.max_workgroup_count[1], "a launch of ", items, " workgroups exceeds the device's grid");
  const std::uint64_t x = (items + y - 1) / y;
  return {static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y), 1};
}

}  // namespace kp
