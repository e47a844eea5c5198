#include "keypose/safetensors.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"

namespace kp {

static_assert(std::endian::native == std::endian::little, "safetensors I/O assumes a little-endian host");

void write_safetensors(std::ostream& out, const SafetensorsFile& f, const std::string& where) {
  nlohmann::json header = nlohmann::json::object();
  std::uint64_t offset = 0;
  for (const auto& [name, t] : f.tensors) {
    std::int64_t n = 1;
    for (auto d : t.shape) n *= d;
    KP_REQUIRE(static_cast<std::size_t>(n) == t.data.size(), where, ": tensor '", name, "' has ", t.data.size(),
               " values for its shape");
    const std::uint64_t bytes = t.data.size() * 4;
    header[name] = {{"dtype", "F32"}, {"shape", t.shape}, {"data_offsets", {offset, offset + bytes}}};
    offset += bytes;
  }
  if (!f.metadata.empty()) header["__metadata__"] = f.metadata;
  std::string text = header.dump();
  while (text.size() % 8) text.push_back(' ');  // data starts 8-byte aligned
  const std::uint64_t len = text.size();
  out.write(reinterpret_cast<const char*>(&len), 8);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  for (const auto& [name, t] : f.tensors)
    out.write(reinterpret_cast<const char*>(t.data.data()), static_cast<std::streamsize>(t.data.size() * 4));
}

void write_safetensors(const std::filesystem::path& path, const SafetensorsFile& f) {
  write_atomically(path, [&](std::ostream& out) { write_safetensors(out, f, path.string()); });
}

SafetensorsFile read_safetensors(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  KP_REQUIRE(in, path.string(), ": cannot open (missing or unreadable)");
  std::error_code ec;
  const std::uint64_t size = std::filesystem::file_size(path, ec);
  KP_REQUIRE(!ec, path.string(), ": cannot read its size (", ec.message(), ")");
  return read_safetensors(in, size, path.string());
}

SafetensorsFile read_safetensors(std::istream& in, const std::uint64_t size, const std::string& where) {
  KP_REQUIRE(size >= 8, where, ": not a safetensors file (", size, " bytes)");
  std::uint64_t len = 0;
  in.read(reinterpret_cast<char*>(&len), 8);
  KP_REQUIRE(len > 0 && len <= size - 8 && len < (100u << 20), where, ": corrupt safetensors header length ", len,
             " (file of ", size, " bytes)");
  std::string text(len, '\0');
  in.read(text.data(), static_cast<std::streamsize>(len));
  KP_REQUIRE(in, where, ": truncated safetensors header");
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(detail::concat(where, ": corrupt safetensors header (", e.what(), ")"));
  }
  KP_REQUIRE(header.is_object(), where, ": corrupt safetensors header (not a JSON object)");
  const std::uint64_t data_size = size - 8 - len;
  SafetensorsFile f;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> ranges;
  for (const auto& [name, e] : header.items()) {
    if (name == "__metadata__") {
      KP_REQUIRE(e.is_object(), where, ": __metadata__ must be an object");
      for (const auto& [k, v] : e.items()) {
        KP_REQUIRE(v.is_string(), where, ": __metadata__ value of '", k, "' must be a string");
        f.metadata[k] = v.get<std::string>();
      }
      continue;
    }
    try {
      const std::string dtype = e.at("dtype").get<std::string>();
      KP_REQUIRE(dtype == "F32", where, ": tensor '", name, "' is ", dtype, "; this project reads float32 (F32)");
      NamedArray a;
      a.shape = e.at("shape").get<std::vector<std::int64_t>>();
      const auto off = e.at("data_offsets").get<std::vector<std::uint64_t>>();
      KP_REQUIRE(off.size() == 2 && off[0] <= off[1] && off[1] <= data_size, where, ": tensor '", name,
                 "' has data outside the file (truncated?)");
      std::uint64_t n = 1;
      for (auto d : a.shape) {
        KP_REQUIRE(d >= 0, where, ": tensor '", name, "' has a negative dimension");
        // Bounded by the data section at every factor, so the product cannot wrap around.
        KP_REQUIRE(d == 0 || n <= data_size / 4 / static_cast<std::uint64_t>(d), where, ": tensor '", name,
                   "' has a shape larger than the file's data");
        n *= static_cast<std::uint64_t>(d);
      }
      KP_REQUIRE(off[1] - off[0] == n * 4, where, ": tensor '", name, "' holds ", off[1] - off[0],
                 " bytes, its shape needs ", n * 4);
      a.data.resize(n);
      in.seekg(static_cast<std::streamoff>(8 + len + off[0]));
      in.read(reinterpret_cast<char*>(a.data.data()), static_cast<std::streamsize>(n * 4));
      KP_REQUIRE(in, where, ": truncated while reading tensor '", name, "'");
      ranges.emplace_back(off[0], off[1]);
      f.tensors.emplace(name, std::move(a));
    } catch (const nlohmann::json::exception& ex) {
      throw Error(detail::concat(where, ": corrupt entry for tensor '", name, "' (", ex.what(), ")"));
    }
  }
  std::sort(ranges.begin(), ranges.end());
  for (std::size_t i = 1; i < ranges.size(); ++i)
    KP_REQUIRE(ranges[i].first >= ranges[i - 1].second, where, ": tensors overlap in the data section (corrupt file)");
  return f;
}

}  // namespace kp
