// A labeler's clicks (clicks.json).
#include "labeling/clicks.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return kp::fuzz::run_on_file(data, size, "clicks.json", [](const auto& p) { kp::label::read_clicks(p); });
}
