// keypose: the command-line tool. `keypose --help` lists the subcommands.
#include "apps/commands.h"
#include "keypose/data/image_io.h"

int main(int argc, char** argv) {
  kp::prepare_exr_codec();  // before any thread: it sets an environment variable
  CLI::App app{"KeyPose: 3D keypoints of transparent objects from stereo, on any Vulkan device", "keypose"};
  kp::app::GlobalOptions global;
  CLI::App* bench = kp::app::add_engine_commands(app, global);
  kp::app::add_bench_data_command(*bench, global);
  kp::app::add_bench_synth_command(*bench, global);
  kp::app::add_bench_find_command(*bench, global);
  kp::app::add_data_command(app, global);
  kp::app::add_synth_command(app, global);
  kp::app::add_board_command(app, global);
  kp::app::add_label_command(app, global);
  kp::app::add_model_command(app, global);
  kp::app::add_train_command(app, global);
  kp::app::add_eval_command(app, global);
  kp::app::add_calibrate_command(app, global);
  kp::app::add_predict_command(app, global);
  kp::app::add_export_onnx_command(app, global);
  kp::app::add_demo_command(app, global);
  kp::app::add_ablate_command(app, global);
  return kp::app::run_app(app, argc, argv);
}
