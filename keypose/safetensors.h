// The safetensors file format (the Hugging Face format, readable by PyTorch's and NumPy's
// safetensors packages): an 8-byte little-endian header length, a JSON header naming each tensor's
// dtype, shape and byte range, then the raw little-endian data. This project stores float32.
#pragma once

#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <map>
#include <string>
#include <vector>

namespace kp {

struct NamedArray {
  std::vector<std::int64_t> shape;
  std::vector<float> data;
};

struct SafetensorsFile {
  std::map<std::string, NamedArray> tensors;
  std::map<std::string, std::string> metadata;  // "__metadata__": string values only
};

// Written to a temporary file and renamed into place.
void write_safetensors(const std::filesystem::path& path, const SafetensorsFile& file);
// The same bytes into a stream (`where` names the file in errors).
void write_safetensors(std::ostream& out, const SafetensorsFile& file, const std::string& where);
// Throws kp::Error naming the file and what is wrong (truncated, bad header, overlapping or
// out-of-range data, a dtype other than F32).
SafetensorsFile read_safetensors(const std::filesystem::path& path);
// Parses `size` bytes of a stream; what it allocates is bounded by `size`.
SafetensorsFile read_safetensors(std::istream& in, std::uint64_t size, const std::string& where);

}  // namespace kp
