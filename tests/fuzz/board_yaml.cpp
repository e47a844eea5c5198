// The board file (board.yaml: tag family, sizes, tag positions).
#include "tags/board.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return kp::fuzz::run_on_file(data, size, "board.yaml", [](const auto& p) { kp::read_board(p); });
}
