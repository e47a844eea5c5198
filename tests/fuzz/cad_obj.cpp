// A CAD keypoint file (OBJ: surface points and one small cube per keypoint).
#include "keypose/data/cad.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return kp::fuzz::run_on_file(data, size, "object.obj", [](const auto& p) { kp::read_cad(p); });
}
