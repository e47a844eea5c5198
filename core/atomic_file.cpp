#include "core/atomic_file.h"

#include <unistd.h>

#include <fstream>

#include "core/error.h"

namespace kp {

void commit_file(const std::filesystem::path& tmp, const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw Error(detail::concat(path.string(), ": cannot write (", ec.message(), ")"));
  }
}

void write_atomically(const std::filesystem::path& path, const std::function<void(std::ostream&)>& write) {
  // The process id keeps two processes writing the same file (a shared cache) off each other's temporary.
  const std::filesystem::path tmp = path.string() + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    KP_REQUIRE(out, tmp.string(), ": cannot create (folder missing or not writable?)");
    write(out);
    out.flush();
    if (!out) {
      out.close();
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw Error(path.string() + ": write failed (disk full?)");
    }
  }
  commit_file(tmp, path);
}

}  // namespace kp
