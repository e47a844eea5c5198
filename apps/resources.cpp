#include "apps/resources.h"

#include <filesystem>
#include <system_error>

namespace kp::app {

namespace fs = std::filesystem;

std::string resource_path(const std::string& relative) {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share/keypose" / relative;
    if (fs::exists(installed, ec)) return installed.string();
  }
  // The build tree: the sample lives with the tests' data.
  const fs::path source(KEYPOSE_SOURCE_DIR);
  return (relative.rfind("tod_sample", 0) == 0 ? source / "tests/data" / relative : source / relative).string();
}

}  // namespace kp::app
