#include "apps/config_file.h"

#include <cstdio>

namespace kp::app {

LoadedConfig read_config(const std::filesystem::path& file, const GlobalOptions& global) {
  LoadedConfig c = load_config(file, global.lenient);
  for (const auto& w : c.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  return c;
}

}  // namespace kp::app
