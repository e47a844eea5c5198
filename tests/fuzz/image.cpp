// An image through the project's one image reader (TOD frames, scans, textures, depth).
#include "keypose/data/image_io.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return kp::fuzz::run_on_file(data, size, "image.png",
                               [](const auto& p) { kp::read_image(p, kp::ImageMode::unchanged, "the image"); });
}
