// Subcommands of the keypose tool. Each registers its options on the CLI11 app and runs when
// chosen; errors surface as kp::Error and become one line on stderr with exit code 1.
#pragma once

#include <CLI/CLI.hpp>

namespace kp::app {

// Options of the tool as a whole; they may stand before or after the subcommand.
struct GlobalOptions {
  std::string device;    // --device: index or name substring (else $KEYPOSE_DEVICE)
  bool lenient = false;  // --lenient: unknown keys in config and board files are warnings, not errors
};

void add_global_options(CLI::App& app, GlobalOptions& global);  // --device, --lenient
void add_devices_command(CLI::App& app, const GlobalOptions& global);
// `bench` with its engine-only subcommands (ops, model); returns it for the data-side ones.
CLI::App* add_bench_command(CLI::App& app, const GlobalOptions& global);
void add_data_command(CLI::App& app, const GlobalOptions& global);
void add_model_command(CLI::App& app, const GlobalOptions& global);
void add_train_command(CLI::App& app, const GlobalOptions& global);
void add_eval_command(CLI::App& app, const GlobalOptions& global);
void add_calibrate_command(CLI::App& app, const GlobalOptions& global);
void add_predict_command(CLI::App& app, const GlobalOptions& global);
void add_export_onnx_command(CLI::App& app, const GlobalOptions& global);
void add_bench_data_command(CLI::App& bench, const GlobalOptions& global);
void add_bench_synth_command(CLI::App& bench, const GlobalOptions& global);
void add_bench_find_command(CLI::App& bench, const GlobalOptions& global);
void add_bench_model_command(CLI::App& bench, const GlobalOptions& global);
void add_synth_command(CLI::App& app, const GlobalOptions& global);
void add_label_command(CLI::App& app, const GlobalOptions& global);
void add_label_export_bop_command(CLI::App& label);  // label export-bop
void add_demo_command(CLI::App& app, const GlobalOptions& global);
void add_ablate_command(CLI::App& app, const GlobalOptions& global);
void add_board_command(CLI::App& app, const GlobalOptions& global);

// Both executables: one subcommand required, --device, devices, bench (returned, for the
// data-side bench subcommands).
CLI::App* add_engine_commands(CLI::App& app, GlobalOptions& global);
// Thrown by a command whose outcome is an exit status other than 0 without an error (keypose
// predict: nothing found in the pair, kExitNotFound); what it had to say is already written.
struct ExitStatus {
  int code;
};
inline constexpr int kExitNotFound = 3;

// Runs the parsed app and turns errors into one line on stderr: the exit code of main.
int run_app(CLI::App& app, int argc, char** argv);

}  // namespace kp::app
