// Subcommands of the keypose tool. Each registers its options on the CLI11 app and runs when
// chosen; errors surface as kp::Error and become one line on stderr with exit code 1.
#pragma once

#include <CLI/CLI.hpp>

namespace kp::app {

struct GlobalOptions {
  std::string device;  // --device: index or name substring (else $KEYPOSE_DEVICE)
};

void add_devices_command(CLI::App& app, const GlobalOptions& global);
void add_bench_command(CLI::App& app, const GlobalOptions& global);
void add_data_command(CLI::App& app);
void add_model_command(CLI::App& app, const GlobalOptions& global);
void add_train_command(CLI::App& app, const GlobalOptions& global);
void add_eval_command(CLI::App& app, const GlobalOptions& global);
void add_predict_command(CLI::App& app, const GlobalOptions& global);
void add_bench_data_command(CLI::App& bench);
void add_bench_synth_command(CLI::App& bench);
void add_synth_command(CLI::App& app);
void add_label_command(CLI::App& app);

}  // namespace kp::app
