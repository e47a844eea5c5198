#include "apps/board_file.h"

#include <cstdio>
#include <string>
#include <vector>

namespace kp::app {

Board read_board_file(const std::filesystem::path& file, const GlobalOptions& global) {
  std::vector<std::string> warnings;
  Board b = read_board(file, global.lenient, &warnings);
  for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  return b;
}

}  // namespace kp::app
