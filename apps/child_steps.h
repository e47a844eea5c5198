// A command made of steps, each this tool run again as a child (the same code a user runs by
// hand), logged to <out>/logs/<step>.log; a finished step is marked in <out>/.steps and reused by
// the next run: keypose demo and keypose ablate.
#pragma once

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace kp::app {

// The arguments as one line (a step's key, and what the step prints).
std::string joined(const std::vector<std::string>& args);

// The steps in order. A step is reused when its marker holds the same command line and no earlier
// step of its chain ran in this invocation (an earlier step's new output invalidates everything
// after it); begin_chain() starts steps that depend on none before them. Paths inside the folder
// are kept relative to it in the markers, so a moved or renamed folder is still reused.
class ChildSteps {
 public:
  // `command` names the steps in errors ("demo step 3 ..."). Step lines go to `say` (stderr under
  // --json, so that stdout holds only the JSON).
  ChildSteps(std::string command, std::filesystem::path out, std::string device, bool lenient, bool quiet, int total,
             std::FILE* say);

  // Runs `keypose args...` unless reused. `outputs` are removed before a run (a half-finished one
  // is not trusted), except that with a `resume` flag an earlier run of the same `resume_key`
  // (the command without what may change, such as --steps) is continued from its checkpoint.
  // `continues`: the command itself continues an interrupted run of the same command line, so
  // its outputs are kept when the last attempt was that command line.
  void run(const std::string& name, const std::string& title, std::vector<std::string> args,
           const std::vector<std::filesystem::path>& outputs, const std::string& resume = "",
           const std::string& resume_key = "", bool continues = false);

  void begin_chain() { upstream_ran_ = false; }

 private:
  // The command line with each argument inside the folder written as <out>/...: what a marker holds.
  std::string portable(const std::string& key) const;

  std::string command_;
  std::filesystem::path out_;
  std::string device_;
  bool lenient_ = false;
  bool quiet_;
  int total_, number_ = 0;
  std::FILE* say_;
  bool upstream_ran_ = false;
  std::filesystem::path exe_;
};

}  // namespace kp::app
