// Files that appear whole or not at all: written to a temporary beside the target and renamed
// into place, so an interrupted or failed write never leaves a half-written file.
#pragma once

#include <filesystem>
#include <functional>
#include <ostream>

namespace kp {

// Opens a binary temporary, lets `write` fill it, checks the stream, renames it over `path`.
void write_atomically(const std::filesystem::path& path, const std::function<void(std::ostream&)>& write);
// For writers that need a file name of their own (image encoders): moves a finished temporary
// into place, or removes it and throws naming `path`.
void commit_file(const std::filesystem::path& tmp, const std::filesystem::path& path);

}  // namespace kp
