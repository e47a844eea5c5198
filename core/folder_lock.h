// One writer per output folder: a second `keypose train` into the folder of a running one would
// interleave their checkpoints. The lock is an flock on FOLDER/.lock, so the kernel drops it when
// its holder exits in any way (kill -9 included) and a stale lock never blocks a resume. The
// holder removes the file when it lets go (a run that ends, fails or is stopped leaves no .lock;
// only a killed one does, and that one blocks nothing).
#pragma once

#include <filesystem>
#include <string>

namespace kp {

class FolderLock {
 public:
  // Creates `dir` if needed and takes its lock; throws kp::Error naming the folder, `what` (the
  // writer, for the message) and the holder's process id when another process holds it.
  FolderLock(const std::filesystem::path& dir, const std::string& what);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  std::filesystem::path file_;
  int fd_ = -1;
};

}  // namespace kp
