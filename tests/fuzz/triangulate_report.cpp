// The labeling's triangulate report (triangulate.json: the keypoints in 3D), read back by propagate and mc.
#include "core/json_yaml.h"
#include "labeling/triangulate.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return kp::fuzz::run_on_file(data, size, "triangulate.json", [](const auto& p) {
    kp::label::triangulate_from_json(kp::read_json_file(p, "the triangulate report"), p.string());
  });
}
