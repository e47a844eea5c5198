// A frame's labels (NNNNNN_L.pbtxt, text protobuf KeyTargets).
#include "keypose/data/tod_io.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return kp::fuzz::run_on_file(data, size, "000000_L.pbtxt", [](const auto& p) { kp::tod::read_labels(p); });
}
