#include "apps/child_process.h"

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include "core/error.h"

extern char** environ;

namespace kp::app {

std::filesystem::path self_executable() { return std::filesystem::read_symlink("/proc/self/exe"); }

int run_logged(const std::filesystem::path& exe, const std::vector<std::string>& args, const std::filesystem::path& log,
               bool quiet) {
  std::filesystem::create_directories(log.parent_path());
  std::ofstream out(log, std::ios::trunc);
  KP_REQUIRE(out, log.string(), ": cannot write the log");
  out << "$ " << exe.string();
  for (const auto& a : args) out << " " << a;
  out << "\n" << std::flush;

  int fd[2];
  KP_REQUIRE(pipe(fd) == 0, "cannot create a pipe: ", std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fd[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, fd[1], STDERR_FILENO);
  posix_spawn_file_actions_addclose(&actions, fd[0]);
  posix_spawn_file_actions_addclose(&actions, fd[1]);

  std::vector<std::string> env_store;
  for (char** e = environ; *e; ++e)
    if (std::strncmp(*e, "KEYPOSE_PROGRESS=", 17) != 0) env_store.emplace_back(*e);
  if (!quiet && isatty(STDERR_FILENO)) env_store.emplace_back("KEYPOSE_PROGRESS=tty");
  std::vector<char*> envp;
  for (auto& e : env_store) envp.push_back(e.data());
  envp.push_back(nullptr);
  std::vector<std::string> argv_store{exe.string()};
  argv_store.insert(argv_store.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_store) argv.push_back(a.data());
  argv.push_back(nullptr);

  pid_t pid = 0;
  const int rc = posix_spawn(&pid, exe.c_str(), &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  close(fd[1]);
  if (rc != 0) {
    close(fd[0]);
    throw Error(detail::concat(exe.string(), ": cannot start (", std::strerror(rc), ")"));
  }
  // Terminal: the bytes as they come. Log: whole lines, a line redrawn with \r kept as its last
  // state, terminal escapes (the bar's "clear line") dropped.
  std::string line;
  bool in_escape = false;
  char buf[4096];
  for (;;) {
    const ssize_t n = read(fd[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    if (!quiet) {
      std::fwrite(buf, 1, static_cast<std::size_t>(n), stderr);
      std::fflush(stderr);
    }
    for (ssize_t i = 0; i < n; ++i) {
      if (in_escape)
        in_escape = !std::isalpha(static_cast<unsigned char>(buf[i]));
      else if (buf[i] == '\033')
        in_escape = true;
      else if (buf[i] == '\r')
        line.clear();
      else if (buf[i] == '\n') {
        out << line << "\n";
        line.clear();
      } else
        line += buf[i];
    }
    out << std::flush;
  }
  if (!line.empty()) out << line << "\n";
  close(fd[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  out << "[exit status " << code << "]\n";
  return code;
}

}  // namespace kp::app
