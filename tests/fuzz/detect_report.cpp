// The labeling's detect report (detect.json: tags and poses per frame), read back by the later steps.
#include "core/json_yaml.h"
#include "labeling/detect.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return kp::fuzz::run_on_file(data, size, "detect.json", [](const auto& p) {
    kp::label::report_from_json(kp::read_json_file(p, "the detect report"), p.string());
  });
}
