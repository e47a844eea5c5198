// A file set is replaced as a unit: a child process killed after each file-system step of a
// commit (through the writer's hook, by _exit, so nothing cleans up) leaves the whole old set or
// the whole new one for readers; the next writer tidies the folder; a failed write keeps the old.
#include "core/file_set.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <fstream>
#include <sstream>

#include "core/error.h"
#include "tests/child_process.h"

namespace kp {
namespace {

namespace fs = std::filesystem;
const std::vector<std::string> kNames = {"model.safetensors", "optimizer.safetensors", "model.json"};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_set(const fs::path& dir, const std::string& version, const std::function<void()>& hook = {}) {
  FileSetWriter w(dir, hook);
  for (const auto& n : kNames)
    w.add(n, [&](std::ostream& out) { out << version << " " << n << std::string(1000, 'x'); });
  w.commit();
}

// Which whole version the readers see; fails on a mix.
std::string version_read(const fs::path& dir) {
  std::string seen;
  for (const auto& n : kNames) {
    const std::string text = slurp(file_set::current(dir, n));
    const std::string v = text.substr(0, text.find(' '));
    EXPECT_EQ(text, v + " " + n + std::string(1000, 'x')) << n << " is not whole";
    if (seen.empty()) seen = v;
    EXPECT_EQ(v, seen) << n << " belongs to another version than " << kNames[0];
  }
  return seen;
}

std::vector<std::string> folder_entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST(FileSet, AProcessKilledAfterAnyStepOfACommitLeavesTheOldSetOrTheNew) {
  const fs::path dir = fs::temp_directory_path() / "keypose_file_set_kill";
  // Three staged files, the manifest written and renamed, three renames, a flush, the manifest removed.
  const int operations = 3 + 2 + 3 + 2;
  for (int kill_after = 1; kill_after <= operations; ++kill_after) {
    fs::remove_all(dir);
    write_set(dir, "old");
    const int status = test::exit_status_of_child([&] {
      int done = 0;
      write_set(dir, "new", [&] {
        if (++done == kill_after) ::_exit(3);
      });
      return 5;
    });
    ASSERT_EQ(status, 3) << "the child did not reach operation " << kill_after;
    // Until the manifest's rename (operation 5) the old set is current, from then on the new one.
    const std::string expected = kill_after < 5 ? "old" : "new";
    EXPECT_EQ(version_read(dir), expected) << "killed after operation " << kill_after;
    // The next writer completes or discards what is left, and the folder holds the set alone.
    file_set::recover(dir);
    EXPECT_EQ(version_read(dir), expected) << "after recovery, killed after operation " << kill_after;
    std::vector<std::string> want = kNames;
    std::sort(want.begin(), want.end());
    EXPECT_EQ(folder_entries(dir), want) << "killed after operation " << kill_after;
    write_set(dir, "later");
    EXPECT_EQ(version_read(dir), "later");
  }
  EXPECT_EQ(folder_entries(dir).size(), kNames.size());
  fs::remove_all(dir);
}

TEST(FileSet, AWriteThatFailsKeepsTheOldSetAndLeavesNothingBehind) {
  const fs::path dir = fs::temp_directory_path() / "keypose_file_set_fail";
  fs::remove_all(dir);
  write_set(dir, "old");
  try {
    FileSetWriter w(dir);
    w.add(kNames[0], [](std::ostream& out) { out << "new"; });
    w.add(kNames[1], [](std::ostream& out) { out.setstate(std::ios::badbit); });
    ADD_FAILURE() << "a failed stream was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("optimizer.safetensors: write failed"), std::string::npos) << e.what();
  }
  EXPECT_EQ(version_read(dir), "old");
  EXPECT_EQ(folder_entries(dir).size(), kNames.size());
  fs::remove_all(dir);
}

// A full disk, as the kernel reports it to a writer over its file-size limit (EFBIG, the same
// path through the stream as ENOSPC): the save fails naming the file, the old set stays.
TEST(FileSet, AFullDiskKeepsTheOldSet) {
  const fs::path dir = fs::temp_directory_path() / "keypose_file_set_full";
  fs::remove_all(dir);
  write_set(dir, "old");
  const int status = test::exit_status_of_child([&] {
    ::signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{4096, 4096};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    try {
      FileSetWriter w(dir);
      w.add(kNames[0], [](std::ostream& out) { out << std::string(1 << 20, 'y'); });
      w.commit();
    } catch (const Error& e) {
      return std::string(e.what()).find("model.safetensors: write failed (disk full?)") != std::string::npos ? 7 : 8;
    }
    return 9;
  });
  EXPECT_EQ(status, 7) << "8: the message does not name the file, 9: the write did not fail";
  EXPECT_EQ(version_read(dir), "old");
  EXPECT_EQ(folder_entries(dir).size(), kNames.size());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace kp
