// Runs a test's step in a forked child, for what must happen in another process: a kill in the
// middle of a write (the child calls _exit, so nothing cleans up), a resource limit, a lock held
// elsewhere. The child's return value is its exit status.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <functional>

namespace kp::test {

// The child's exit status (0-255), or -1 when the fork failed or the child did not exit normally.
inline int exit_status_of_child(const std::function<int()>& child) {
  const pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    int status = 99;
    try {
      status = child();
    } catch (...) { status = 98; }
    ::_exit(status);
  }
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

}  // namespace kp::test
