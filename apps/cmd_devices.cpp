// keypose devices: the Vulkan devices this machine offers, the one the engine would pick, and the
// limits that matter to it.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "core/error.h"
#include "engine/device_info.h"

namespace kp::app {

void add_global_options(CLI::App& app, GlobalOptions& global) {
  app.add_option("--device", global.device,
                 "Vulkan device: index or part of its name (default: $KEYPOSE_DEVICE, else the first discrete GPU, "
                 "else device 0); before or after the subcommand");
  app.add_flag("--lenient", global.lenient,
               "Read config and board files with unknown keys as warnings (default: an error naming the closest "
               "known key, since a typo would otherwise become a default)");
  // Subcommands made after this pass options they do not know to the tool itself, so
  // `keypose eval ... --device 1` works as `keypose --device 1 eval ...` does.
  app.fallthrough();
}

namespace {

std::string gib(std::uint64_t b) {
  char s[32];
  std::snprintf(s, sizeof s, "%.1f GiB", static_cast<double>(b) / (1ull << 30));
  return s;
}
std::string mib(std::uint64_t b) {
  char s[32];
  std::snprintf(s, sizeof s, "%.0f MiB", static_cast<double>(b) / (1ull << 20));
  return s;
}

nlohmann::json to_json(const DeviceInfo& d, bool chosen) {
  return {{"index", d.index},
          {"name", d.name},
          {"type", d.type},
          {"api_version", d.api_version},
          {"driver", d.driver},
          {"chosen", chosen},
          {"supported", d.supported},
          {"unsupported_reason", d.unsupported_reason},
          {"device_local_bytes", d.device_local_bytes},
          {"max_storage_buffer_range", d.max_storage_buffer_range},
          {"max_allocation_bytes", d.max_allocation_bytes},
          {"max_push_constants", d.max_push_constants},
          {"max_workgroup_invocations", d.max_workgroup_invocations},
          {"max_workgroup_count", {d.max_workgroup_count[0], d.max_workgroup_count[1], d.max_workgroup_count[2]}},
          {"max_shared_memory", d.max_shared_memory},
          {"subgroup_size", d.subgroup_size},
          {"subgroup_shuffle", d.subgroup_shuffle},
          {"timestamps", d.timestamps},
          {"float16", d.float16},
          {"int64", d.int64},
          {"cooperative_matrix", d.cooperative_matrix}};
}

}  // namespace

void add_devices_command(CLI::App& app, const GlobalOptions& global) {
  auto* cmd = app.add_subcommand("devices", "List Vulkan devices, the one chosen, and its key limits");
  auto json = std::make_shared<bool>(false);
  cmd->add_flag("--json", *json, "Print JSON instead of a table");
  cmd->callback([json, &global] {
    const auto devices = list_devices();
    std::string choice_error;
    const DeviceInfo* chosen = nullptr;
    try {
      chosen = &choose_device(devices, global.device);
    } catch (const Error& e) { choice_error = e.what(); }
    if (*json) {
      nlohmann::json j;
      j["devices"] = nlohmann::json::array();
      for (auto& d : devices) j["devices"].push_back(to_json(d, chosen == &d));
      j["chosen"] = chosen ? nlohmann::json(chosen->index) : nlohmann::json(nullptr);
      if (!choice_error.empty()) j["error"] = choice_error;
      std::printf("%s\n", j.dump(2).c_str());
    } else {
      for (auto& d : devices) {
        std::printf("%s %u: %s (%s, Vulkan %s)%s\n", chosen == &d ? "*" : " ", d.index, d.name.c_str(), d.type.c_str(),
                    d.api_version.c_str(), d.supported ? "" : ("  unsupported: " + d.unsupported_reason).c_str());
        if (!d.driver.empty()) std::printf("      driver: %s\n", d.driver.c_str());
        std::printf("      memory %s, max allocation %s, maxStorageBufferRange %s\n", gib(d.device_local_bytes).c_str(),
                    mib(d.max_allocation_bytes).c_str(), mib(d.max_storage_buffer_range).c_str());
        std::printf("      workgroup: %u invocations, %u B shared, subgroup %u; push constants %u B\n",
                    d.max_workgroup_invocations, d.max_shared_memory, d.subgroup_size, d.max_push_constants);
        std::printf("      timestamps %s, fp16 %s, int64 %s, cooperative matrix %s\n", d.timestamps ? "yes" : "no",
                    d.float16 ? "yes" : "no", d.int64 ? "yes" : "no", d.cooperative_matrix ? "yes" : "no");
      }
      if (chosen)
        std::printf("chosen: %u (%s); pick another with --device or KEYPOSE_DEVICE (index or name part)\n",
                    chosen->index, chosen->name.c_str());
      else
        std::printf("no device chosen: %s\n", choice_error.c_str());
    }
    if (!chosen) throw Error(choice_error);
  });
}

}  // namespace kp::app
