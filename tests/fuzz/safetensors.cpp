// A checkpoint's weights or optimizer state (model.safetensors, optimizer.safetensors).
#include "keypose/safetensors.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return kp::fuzz::run_on_file(data, size, "model.safetensors", [](const auto& p) { kp::read_safetensors(p); });
}
