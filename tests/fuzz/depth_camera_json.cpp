// The depth camera description of `label warp-depth`.
#include "labeling/warp_depth.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return kp::fuzz::run_on_file(data, size, "depth_camera.json", [](const auto& p) { kp::label::read_depth_camera(p); });
}
