// The labeling page's files (labeling/web/), compiled into the binary by cmake/EmbedFiles.cmake
// so `keypose label serve` works offline and without files beside the binary.
#pragma once

#include <cstddef>
#include <string_view>

namespace kp::label {

struct WebFile {
  const char* path;  // relative to labeling/web/, e.g. "page.js"
  const unsigned char* data;
  std::size_t size;
};

extern const WebFile kWebFiles[];  // ends with {nullptr, nullptr, 0}

// The file at `path`, or nullptr.
const WebFile* find_web_file(std::string_view path);

}  // namespace kp::label
