// keypose-bench: the engine and model benchmarks alone (devices, bench ops, bench model). It
// links no OpenCV, protobuf or image codecs, so it can be carried with a handful of libraries to
// a GPU machine that has no package access (scripts/gpu-pack.sh, scripts/gpu-check.sh).
#include "apps/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"KeyPose benchmarks: engine kernels and the full network on a Vulkan device", "keypose-bench"};
  kp::app::GlobalOptions global;
  kp::app::add_engine_commands(app, global);
  return kp::app::run_app(app, argc, argv);
}
