// Several files in one folder replaced as one unit (a checkpoint: weights, optimizer state and
// the description that says how to read them). A process killed at any moment, or a failed
// write, leaves the folder with the whole previous set or the whole new one, never a mix.
//
// How: the new files are staged beside the old ones as NAME.next and flushed to disk; then a
// manifest (.commit, listing the names) appears by an atomic rename: from that moment the new set
// is the current one. Each NAME.next is renamed over NAME and the manifest removed. A crash
// before the manifest leaves stray .next files that the next writer removes; a crash after it
// leaves a manifest that readers follow (FileSet::current) and the next writer completes.
#pragma once

#include <filesystem>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

namespace kp {

class FileSetWriter {
 public:
  // Finishes or discards what an interrupted writer left in `dir` (creating `dir` if needed).
  // `after_each_operation` is called after every file-system step of commit(); tests use it to
  // kill the process at each of them.
  explicit FileSetWriter(std::filesystem::path dir, std::function<void()> after_each_operation = {});
  // Removes the staged files of a set that was never committed.
  ~FileSetWriter();
  FileSetWriter(const FileSetWriter&) = delete;
  FileSetWriter& operator=(const FileSetWriter&) = delete;

  // Stages `name` (a plain file name in the folder): `write` fills it, the stream is checked
  // and the file flushed to disk. Throws kp::Error naming the file (disk full, not writable).
  void add(const std::string& name, const std::function<void(std::ostream&)>& write);
  // Makes the staged files the current set.
  void commit();

 private:
  void step() const;
  std::filesystem::path dir_;
  std::function<void()> after_each_operation_;
  std::vector<std::string> staged_;
  bool committed_ = false;
};

namespace file_set {
// The path to read `name` from: its staged copy while an interrupted commit has not been
// completed, the file itself otherwise. Reading never changes the folder.
std::filesystem::path current(const std::filesystem::path& dir, const std::string& name);
// Completes an interrupted commit or removes an uncommitted staged set; what a writer does first.
void recover(const std::filesystem::path& dir);
}  // namespace file_set

}  // namespace kp
