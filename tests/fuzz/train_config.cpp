// A training config (YAML with the reference's keys; default_file includes resolve beside it).
#include "keypose/data/config.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return kp::fuzz::run_on_file(data, size, "config.yaml", [](const auto& p) { kp::load_config(p); });
}
