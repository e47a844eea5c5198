#include "core/file_set.h"

#include <fcntl.h>
#include <unistd.h>

#include <fstream>

#include "core/error.h"

namespace kp {

namespace fs = std::filesystem;

namespace {

constexpr const char* kManifest = ".commit";
constexpr const char* kManifestTmp = ".commit.tmp";  // written whole, then renamed to kManifest
constexpr const char* kStaged = ".next";

fs::path staged_path(const fs::path& dir, const std::string& name) { return dir / (name + kStaged); }

// Flushes a file (or a folder's entries) to the disk: a checkpoint must survive a power cut too.
void sync_path(const fs::path& p) {
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return;  // nothing to flush is no reason to fail the save
  ::fsync(fd);
  ::close(fd);
}

std::vector<std::string> read_manifest(const fs::path& dir) {
  std::vector<std::string> names;
  std::ifstream in(dir / kManifest);
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line.find('/') == std::string::npos) names.push_back(line);
  return names;
}

void remove_quietly(const fs::path& p) {
  std::error_code ec;
  fs::remove(p, ec);
}

}  // namespace

namespace file_set {

fs::path current(const fs::path& dir, const std::string& name) {
  if (fs::exists(dir / kManifest) && fs::exists(staged_path(dir, name))) {
    for (const auto& n : read_manifest(dir))
      if (n == name) return staged_path(dir, name);
  }
  return dir / name;
}

void recover(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir / kManifest)) {
    for (const auto& name : read_manifest(dir))
      if (fs::exists(staged_path(dir, name))) {
        fs::rename(staged_path(dir, name), dir / name, ec);
        KP_REQUIRE(!ec, (dir / name).string(), ": cannot complete the interrupted save (", ec.message(), ")");
      }
    sync_path(dir);
    remove_quietly(dir / kManifest);
  }
  remove_quietly(dir / kManifestTmp);
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == kStaged) remove_quietly(e.path());
}

}  // namespace file_set

FileSetWriter::FileSetWriter(fs::path dir, std::function<void()> after_each_operation)
    : dir_(std::move(dir)), after_each_operation_(std::move(after_each_operation)) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  KP_REQUIRE(fs::is_directory(dir_), dir_.string(), ": cannot create the folder (", ec.message(), ")");
  file_set::recover(dir_);
}

FileSetWriter::~FileSetWriter() {
  if (committed_) return;
  for (const auto& name : staged_) remove_quietly(staged_path(dir_, name));
}

void FileSetWriter::step() const {
  if (after_each_operation_) after_each_operation_();
}

void FileSetWriter::add(const std::string& name, const std::function<void(std::ostream&)>& write) {
  KP_REQUIRE(!committed_, dir_.string(), ": file set already committed");
  KP_REQUIRE(!name.empty() && name.find('/') == std::string::npos && name != kManifest, dir_.string(),
             ": bad file name '", name, "' in a file set");
  const fs::path tmp = staged_path(dir_, name);
  staged_.push_back(name);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    KP_REQUIRE(out, tmp.string(), ": cannot create (folder not writable?)");
    write(out);
    out.flush();
    KP_REQUIRE(out, (dir_ / name).string(), ": write failed (disk full?); the previous version is kept");
  }
  sync_path(tmp);
  step();
}

void FileSetWriter::commit() {
  KP_REQUIRE(!committed_, dir_.string(), ": file set already committed");
  // The manifest is written whole under a temporary name, then renamed: its appearance is the commit.
  const fs::path manifest_tmp = dir_ / kManifestTmp;
  {
    std::ofstream out(manifest_tmp, std::ios::trunc);
    for (const auto& name : staged_) out << name << "\n";
    out.flush();
    if (!out) {
      remove_quietly(manifest_tmp);
      throw Error(
          detail::concat((dir_ / kManifest).string(), ": write failed (disk full?); the previous version is kept"));
    }
  }
  sync_path(manifest_tmp);
  step();
  std::error_code ec;
  fs::rename(manifest_tmp, dir_ / kManifest, ec);
  if (ec) {
    remove_quietly(manifest_tmp);
    throw Error(detail::concat((dir_ / kManifest).string(), ": cannot write (", ec.message(),
                               "); the previous version is kept"));
  }
  sync_path(dir_);
  committed_ = true;  // from here on the new set is current: never remove its staged files
  step();
  for (const auto& name : staged_) {
    fs::rename(staged_path(dir_, name), dir_ / name, ec);
    KP_REQUIRE(!ec, (dir_ / name).string(), ": cannot move into place (", ec.message(),
               "); the next save or --resume completes it");
    step();
  }
  sync_path(dir_);
  step();
  remove_quietly(dir_ / kManifest);
  step();
}

}  // namespace kp
