// A training config as every command reads it: unknown keys are errors naming the closest known
// key, or with the tool's --lenient warnings printed to stderr (apps/board_file.h: the same for
// board files).
#pragma once

#include <filesystem>

#include "apps/commands.h"
#include "keypose/data/config.h"

namespace kp::app {

LoadedConfig read_config(const std::filesystem::path& file, const GlobalOptions& global);

}  // namespace kp::app
