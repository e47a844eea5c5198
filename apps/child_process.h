// Runs this program again as a child process (another subcommand) with its stdout and stderr
// shown on our stderr as they come and kept in a log file: the demo's steps.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace kp::app {

// The running executable (/proc/self/exe).
std::filesystem::path self_executable();

// Runs `exe args...`; everything it prints goes to the log (progress-bar redraws collapsed to
// their last state) and, unless quiet, to our stderr. KEYPOSE_PROGRESS=tty is set for the child
// when our stderr is a terminal, so it draws bars although its output is a pipe. Returns the
// exit status (128 + signal when killed).
int run_logged(const std::filesystem::path& exe, const std::vector<std::string>& args, const std::filesystem::path& log,
               bool quiet);

}  // namespace kp::app
