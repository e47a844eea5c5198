// A sequence's data_params.pbtxt (text protobuf DataParams).
#include "keypose/data/tod_io.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return kp::fuzz::run_on_file(data, size, "data_params.pbtxt", [](const auto& p) { kp::tod::read_data_params(p); });
}
