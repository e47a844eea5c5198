// The kernel tuning cache (lines of "key = v1 v2 ..."), read and then queried.
#include "engine/tuning.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return kp::fuzz::run_on_file(data, size, "tuning.txt", [](const auto& p) {
    const kp::TuningCache cache(p.string());
    (void)cache.get("conv2d 8 16 16 80 96 3 2 0");
  });
}
