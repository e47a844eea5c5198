// What every fuzz target shares: the input goes into a file (each reader is fuzzed through the
// path a user's file takes), the reader runs, and only kp::Error may come out. Any other
// exception is a reader that lets a library's error escape unexplained: a finding, so abort.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <typeinfo>
#include <unistd.h>

#include "core/error.h"

namespace kp::fuzz {

// A folder of this process's own under the temporary folder.
inline const std::filesystem::path& work_dir() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("keypose-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

// Writes the input to work_dir()/name and calls read(path).
template <class Read>
int run_on_file(const std::uint8_t* data, std::size_t size, const std::string& name, Read read) {
  const std::filesystem::path path = work_dir() / name;
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    read(path);
  } catch (const Error&) {
    // the expected outcome for bad input
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: %s let a %s escape: %s\n", name.c_str(), typeid(e).name(), e.what());
    std::abort();
  }
  return 0;
}

}  // namespace kp::fuzz
