#include "core/folder_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "core/error.h"

namespace kp {

FolderLock::FolderLock(const std::filesystem::path& dir, const std::string& what) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  KP_REQUIRE(std::filesystem::is_directory(dir), dir.string(), ": cannot create the folder (", ec.message(), ")");
  file_ = dir / ".lock";
  // The holder removes the file when it lets go, so a lock taken on a file that was removed (and
  // perhaps created anew by a third process) meanwhile is not the folder's lock: try again.
  for (int attempt = 0;; ++attempt) {
    fd_ = ::open(file_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    KP_REQUIRE(fd_ >= 0, file_.string(), ": cannot create (", std::strerror(errno), ")");
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      char holder[32] = {};
      const ssize_t n = ::pread(fd_, holder, sizeof holder - 1, 0);
      ::close(fd_);
      fd_ = -1;
      std::string pid = n > 0 ? std::string(holder, static_cast<std::size_t>(n)) : "";
      while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
      throw Error(detail::concat(dir.string(), ": another ", what, " is writing to this folder",
                                 pid.empty() ? std::string() : " (process " + pid + ")",
                                 "; wait for it to finish, stop it, or choose another folder"));
    }
    struct stat held {
    }, named{};
    if (::fstat(fd_, &held) == 0 && ::stat(file_.c_str(), &named) == 0 && held.st_ino == named.st_ino &&
        held.st_dev == named.st_dev)
      break;
    ::close(fd_);
    fd_ = -1;
    KP_REQUIRE(attempt < 100, file_.string(), ": the lock file keeps being replaced; is another process removing it?");
  }
  const std::string me = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) == 0) (void)::pwrite(fd_, me.data(), me.size(), 0);
}

FolderLock::~FolderLock() {
  if (fd_ < 0) return;
  ::unlink(file_.c_str());  // removed while still held: nothing is left behind in the folder
  ::close(fd_);             // closing drops the flock
}

}  // namespace kp
