// A board file as every command reads it: unknown keys are errors naming the closest known key,
// or with the tool's --lenient warnings printed to stderr.
#pragma once

#include <filesystem>

#include "apps/commands.h"
#include "tags/board.h"

namespace kp::app {

Board read_board_file(const std::filesystem::path& file, const GlobalOptions& global);

}  // namespace kp::app
