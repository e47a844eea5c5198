// What both executables (keypose, keypose-bench) share: the engine-side commands and the
// error handling that turns a failure into a message and an exit code.
#include <cstdio>
#include <exception>

#include "apps/commands.h"
#include "apps/mpi_job.h"
#include "core/error.h"
#include "core/version.h"

namespace kp::app {

CLI::App* add_engine_commands(CLI::App& app, GlobalOptions& global) {
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(app.get_name() + " " + kVersion));
  add_global_options(app, global);
  add_devices_command(app, global);
  return add_bench_command(app, global);
}

namespace {
// A failure on one rank of a data-parallel job ends all of them: the others would otherwise wait
// in their next collective for a rank that is gone.
int fail(CLI::App& app, const char* kind, const char* what, int code) {
  if (const Job* job = current_job(); job && job->size() > 1) abort_job(app.get_name(), what, code);
  leave_job();
  std::fprintf(stderr, "%s: %s: %s\n", app.get_name().c_str(), kind, what);
  return code;
}
}  // namespace

int run_app(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    leave_job();  // every rank stops alike (an interrupted run exits 130 on each)
    return app.exit(e);
  } catch (const ExitStatus& e) {
    leave_job();
    return e.code;
  } catch (const kp::Error& e) { return fail(app, "error", e.what(), 1); } catch (const std::exception& e) {
    return fail(app, "unexpected error", e.what(), 2);
  }
  leave_job();
  return 0;
}

}  // namespace kp::app
