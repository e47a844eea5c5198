// A checkpoint's description (model.json: the model spec and the training config it embeds).
#include "keypose/checkpoint.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return kp::fuzz::run_on_file(data, size, "model.json",
                               [](const auto& p) { kp::read_checkpoint_info(p.parent_path()); });
}
