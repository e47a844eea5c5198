// keypose: the command-line tool. `keypose --help` lists the subcommands.
#include <cstdio>
#include <exception>

#include "apps/commands.h"
#include "engine/error.h"

int main(int argc, char** argv) {
  CLI::App app{"KeyPose: 3D keypoints of transparent objects from stereo, on any Vulkan device"};
  app.require_subcommand(1);
  kp::app::GlobalOptions global;
  app.add_option("--device", global.device,
                 "Vulkan device: index or part of its name (default: $KEYPOSE_DEVICE, else the first discrete GPU, "
                 "else device 0)");
  kp::app::add_devices_command(app, global);
  kp::app::add_bench_command(app, global);
  kp::app::add_data_command(app);
  kp::app::add_synth_command(app);
  kp::app::add_label_command(app);
  kp::app::add_model_command(app, global);
  kp::app::add_train_command(app, global);
  kp::app::add_eval_command(app, global);
  kp::app::add_predict_command(app, global);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const kp::Error& e) {
    std::fprintf(stderr, "keypose: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "keypose: unexpected error: %s\n", e.what());
    return 2;
  }
  return 0;
}
