// What both executables (keypose, keypose-bench) share: the engine-side commands and the
// error handling that turns a failure into a message and an exit code.
#include <cstdio>
#include <exception>

#include "apps/commands.h"
#include "core/error.h"

namespace kp::app {

CLI::App* add_engine_commands(CLI::App& app, GlobalOptions& global) {
  app.require_subcommand(1);
  add_device_option(app, global);
  add_devices_command(app, global);
  return add_bench_command(app, global);
}

int run_app(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) { return app.exit(e); } catch (const kp::Error& e) {
    std::fprintf(stderr, "%s: error: %s\n", app.get_name().c_str(), e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: unexpected error: %s\n", app.get_name().c_str(), e.what());
    return 2;
  }
  return 0;
}

}  // namespace kp::app
