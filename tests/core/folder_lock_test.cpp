// A folder's lock keeps a second writer out with a message naming the folder and the holder,
// and a holder that dies (kill -9) leaves nothing that blocks the next writer.
#include "core/folder_lock.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <string>

#include "core/error.h"
#include "tests/child_process.h"

namespace kp {
namespace {

namespace fs = std::filesystem;

TEST(FolderLock, ASecondWriterIsRefusedWithTheHolderNamed) {
  const fs::path dir = fs::temp_directory_path() / "keypose_folder_lock";
  fs::remove_all(dir);
  {
    const FolderLock mine(dir, "keypose train");
    const int status = test::exit_status_of_child([&] {
      try {
        const FolderLock theirs(dir, "keypose train");
      } catch (const Error& e) {
        const std::string m = e.what();
        const bool named = m.find(dir.string()) != std::string::npos &&
                           m.find("another keypose train is writing") != std::string::npos &&
                           m.find("process " + std::to_string(::getppid())) != std::string::npos;
        return named ? 7 : 8;
      }
      return 9;
    });
    EXPECT_EQ(status, 7) << "8: the message misses the folder or the holder, 9: not refused";
  }
  // Released: no .lock is left in the folder, and the next writer gets it.
  EXPECT_FALSE(fs::exists(dir / ".lock")) << "a released lock left its file behind";
  EXPECT_NO_THROW(FolderLock(dir, "keypose train"));
  EXPECT_FALSE(fs::exists(dir / ".lock"));
  fs::remove_all(dir);
}

TEST(FolderLock, AKilledHolderLeavesTheFolderFree) {
  const fs::path dir = fs::temp_directory_path() / "keypose_folder_lock_killed";
  fs::remove_all(dir);
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const FolderLock held(dir, "keypose train");
    char c = 1;
    (void)::write(ready[1], &c, 1);
    ::pause();
    ::_exit(0);
  }
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  EXPECT_THROW(FolderLock(dir, "keypose train"), Error);
  ::kill(pid, SIGKILL);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_NO_THROW(FolderLock(dir, "keypose train"));
  ::close(ready[0]);
  ::close(ready[1]);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace kp
