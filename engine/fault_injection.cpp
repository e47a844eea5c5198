#include "engine/fault_injection.h"

#include <cstdlib>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "core/error.h"

namespace kp {

namespace {

struct Injection {
  std::string call;
  VkResult result = VK_SUCCESS;
  long from = 0;
  bool onwards = false;
};

VkResult result_named(const std::string& name, const std::string& spec) {
  static const std::map<std::string, VkResult> names{{"VK_ERROR_DEVICE_LOST", VK_ERROR_DEVICE_LOST},
                                                     {"VK_TIMEOUT", VK_TIMEOUT},
                                                     {"VK_ERROR_OUT_OF_DEVICE_MEMORY", VK_ERROR_OUT_OF_DEVICE_MEMORY},
                                                     {"VK_ERROR_OUT_OF_HOST_MEMORY", VK_ERROR_OUT_OF_HOST_MEMORY}};
  const auto it = names.find(name);
  KP_REQUIRE(it != names.end(), "KEYPOSE_INJECT_VK entry '", spec, "': unknown result '", name,
             "' (VK_ERROR_DEVICE_LOST, VK_TIMEOUT, VK_ERROR_OUT_OF_DEVICE_MEMORY or VK_ERROR_OUT_OF_HOST_MEMORY)");
  return it->second;
}

std::vector<Injection> parse(const char* env) {
  std::vector<Injection> out;
  if (!env || !*env) return out;
  std::string all(env);
  std::size_t start = 0;
  while (start <= all.size()) {
    const std::size_t comma = all.find(',', start);
    const std::string spec = all.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    start = comma == std::string::npos ? all.size() + 1 : comma + 1;
    if (spec.empty()) continue;
    const std::size_t eq = spec.find('='), at = spec.find('@');
    KP_REQUIRE(eq != std::string::npos && at != std::string::npos && eq < at, "KEYPOSE_INJECT_VK entry '", spec,
               "': expected CALL=RESULT@N or CALL=RESULT@N+");
    Injection i;
    i.call = spec.substr(0, eq);
    i.result = result_named(spec.substr(eq + 1, at - eq - 1), spec);
    std::string n = spec.substr(at + 1);
    if (!n.empty() && n.back() == '+') {
      i.onwards = true;
      n.pop_back();
    }
    char* end = nullptr;
    i.from = std::strtol(n.c_str(), &end, 10);
    KP_REQUIRE(!n.empty() && *end == 0 && i.from >= 1, "KEYPOSE_INJECT_VK entry '", spec,
               "': the call number must be a positive integer");
    out.push_back(i);
  }
  return out;
}

}  // namespace

VkResult injected_result(const char* call) {
  static const std::vector<Injection> injections = parse(std::getenv("KEYPOSE_INJECT_VK"));
  if (injections.empty()) return VK_SUCCESS;
  static std::mutex mutex;
  static std::map<std::string, long> counts;
  std::lock_guard lock(mutex);
  const long n = ++counts[call];
  for (const auto& i : injections)
    if (i.call == call && (n == i.from || (i.onwards && n > i.from))) return i.result;
  return VK_SUCCESS;
}

}  // namespace kp
