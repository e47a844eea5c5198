#include "keypose/data/image_io.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <optional>

#include "core/error.h"

namespace kp {

namespace {

struct DeclaredSize {
  std::uint32_t width = 0, height = 0;
};

// A PNG's size, from its IHDR chunk (bytes 16-23, big-endian).
std::optional<DeclaredSize> png_size(const std::string& head) {
  static constexpr unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (head.size() < 24 || !std::equal(kSignature, kSignature + 8, head.begin(),
                                      [](unsigned char a, char b) { return a == static_cast<unsigned char>(b); }))
    return std::nullopt;
  auto be32 = [&](std::size_t i) {
    return std::uint32_t{static_cast<unsigned char>(head[i])} << 24 |
           std::uint32_t{static_cast<unsigned char>(head[i + 1])} << 16 |
           std::uint32_t{static_cast<unsigned char>(head[i + 2])} << 8 | static_cast<unsigned char>(head[i + 3]);
  };
  return DeclaredSize{be32(16), be32(20)};
}

// A JPEG's size, from its first start-of-frame segment (SOF0-SOF15 but DHT, JPG and DAC), found
// by walking the segments from the start of the file; {0, 0} when none is found.
std::optional<DeclaredSize> jpeg_size(std::ifstream& in) {
  unsigned char soi[2];
  in.seekg(0);
  if (!in.read(reinterpret_cast<char*>(soi), 2) || soi[0] != 0xFF || soi[1] != 0xD8) return std::nullopt;
  for (;;) {
    unsigned char marker[4];
    if (!in.read(reinterpret_cast<char*>(marker), 4) || marker[0] != 0xFF) return DeclaredSize{};
    const unsigned m = marker[1];
    const std::uint32_t length = std::uint32_t{marker[2]} << 8 | marker[3];
    if (m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC) {
      unsigned char sof[5];
      if (!in.read(reinterpret_cast<char*>(sof), 5)) return DeclaredSize{};
      return DeclaredSize{std::uint32_t{sof[3]} << 8 | sof[4], std::uint32_t{sof[1]} << 8 | sof[2]};
    }
    if (length < 2) return DeclaredSize{};
    in.seekg(length - 2, std::ios::cur);
  }
}

// The size of an OpenEXR attribute of this type: its fixed size, kVariable for the types whose
// size the header states (bounded by the file), kUnknownType for the rest (refused).
constexpr int kVariable = -1, kUnknownType = -2;
int exr_type_size(const std::string& type) {
  static const std::array<std::pair<const char*, int>, 21> kTypes{{{"box2i", 16},
                                                                   {"box2f", 16},
                                                                   {"compression", 1},
                                                                   {"lineOrder", 1},
                                                                   {"envmap", 1},
                                                                   {"float", 4},
                                                                   {"double", 8},
                                                                   {"int", 4},
                                                                   {"v2i", 8},
                                                                   {"v2f", 8},
                                                                   {"v2d", 16},
                                                                   {"v3i", 12},
                                                                   {"v3f", 12},
                                                                   {"v3d", 24},
                                                                   {"m33f", 36},
                                                                   {"m44f", 64},
                                                                   {"chromaticities", 32},
                                                                   {"rational", 8},
                                                                   {"chlist", kVariable},
                                                                   {"string", kVariable},
                                                                   {"floatvector", kVariable}}};
  for (const auto& [name, size] : kTypes)
    if (type == name) return size;
  return kUnknownType;
}

// An OpenEXR file's size, from the dataWindow attribute of its header (a box2i: xMin, yMin, xMax,
// yMax as little-endian int32); the header is a list of (name, type, int32 size, value) up to an
// empty name, walked whole (OpenEXR keeps the last of a repeated attribute, so a second
// dataWindow is refused rather than trusted). Only single-part scanline images are read (the
// dataset's depth images): a tiled, deep or multi-part file is refused (its other attributes size
// what OpenEXR allocates). `problem` says why when the magic number matched but the file is
// refused; {0, 0} when the header ends or is cut before a dataWindow.
std::optional<DeclaredSize> exr_size(std::ifstream& in, std::string& problem) {
  unsigned char head[8];
  in.seekg(0);
  if (!in.read(reinterpret_cast<char*>(head), 8) || head[0] != 0x76 || head[1] != 0x2f || head[2] != 0x31 ||
      head[3] != 0x01)
    return std::nullopt;
  constexpr unsigned char kTiled = 0x02, kDeep = 0x08, kMultipart = 0x10;  // version flag bits 9, 11, 12
  if (head[5] & (kTiled | kDeep | kMultipart)) {
    problem = "a tiled, deep or multi-part OpenEXR file; only scanline images are read";
    return DeclaredSize{};
  }
  auto read_string = [&](std::string& out) {
    out.clear();
    for (char c; in.get(c);) {
      if (c == '\0') return true;
      if (out.size() >= 255) return false;
      out += c;
    }
    return false;
  };
  auto le32 = [](const unsigned char* b) {
    return static_cast<std::int32_t>(std::uint32_t{b[0]} | std::uint32_t{b[1]} << 8 | std::uint32_t{b[2]} << 16 |
                                     std::uint32_t{b[3]} << 24);
  };
  in.seekg(0, std::ios::end);
  const std::streamoff length = in.tellg();
  in.seekg(8);
  std::optional<DeclaredSize> found;
  for (std::string name, type; read_string(name);) {
    if (name.empty()) return found ? found : DeclaredSize{};  // the header's end
    if (!read_string(type)) break;
    unsigned char size_bytes[4];
    if (!in.read(reinterpret_cast<char*>(size_bytes), 4)) break;
    const std::int32_t size = le32(size_bytes);
    // OpenEXR allocates each attribute's declared size (an unknown type as opaque bytes): none may
    // reach past the file's end.
    if (size < 0 || static_cast<std::streamoff>(in.tellg()) + size > length) {
      problem = "its header declares an attribute past the end of the file (cut short or corrupt)";
      return DeclaredSize{};
    }
    // The attribute types OpenEXR reads with their declared size or a fixed one: a mismatch would
    // put its parse out of step with this walk, and an unknown type (read as opaque bytes) or a
    // preview (whose pixels its own value sizes) could allocate what this walk did not bound.
    const int fixed = exr_type_size(type);
    if (fixed == kUnknownType || (fixed >= 0 && size != fixed)) {
      problem = "its header holds an attribute '" + name + "' of type '" + type + "' and size " + std::to_string(size) +
                " that this reader does not take";
      return DeclaredSize{};
    }
    // OpenEXR's line buffers grow with the channels times the width: a depth image has one to
    // four channels, and is at most 4096 x 4096 (below).
    constexpr std::int32_t kMaxChannelList = 256;
    if (type == "chlist") {
      // OpenEXR reads a channel list up to its empty name, whatever its declared size: it must end
      // exactly there, or OpenEXR's reading and this walk part ways.
      std::string list(static_cast<std::size_t>(std::min(size, kMaxChannelList)), '\0');
      const std::streamoff at = in.tellg();
      std::size_t i = 0;
      bool ended = size <= kMaxChannelList && in.read(list.data(), size);
      while (ended && i < list.size() && list[i] != '\0') {
        i = list.find('\0', i);
        if (i == std::string::npos || i + 17 > list.size())
          ended = false;
        else
          i += 17;  // the name's null, then type, linear, reserved and two samplings: 16 bytes
      }
      if (!ended || i + 1 != list.size()) {
        problem = "its channel list is malformed or longer than an image's of a few channels";
        return DeclaredSize{};
      }
      in.seekg(at);
    }
    if (name != "dataWindow") {
      in.seekg(size, std::ios::cur);
      continue;
    }
    unsigned char box[16];
    if (found || type != "box2i" || size != 16 || !in.read(reinterpret_cast<char*>(box), 16)) {
      problem = "its header's dataWindow is repeated or malformed";
      return DeclaredSize{};
    }
    const std::int64_t w = std::int64_t{le32(box + 8)} - le32(box) + 1,
                       h = std::int64_t{le32(box + 12)} - le32(box + 4) + 1;
    if (w <= 0 || h <= 0) break;
    constexpr std::int64_t kMaxSide = 4096;  // 16 Mpx: float pixels and OpenEXR's buffers stay well under 1 GiB
    if (w > kMaxSide || h > kMaxSide) {
      problem = "it declares " + std::to_string(w) + "x" + std::to_string(h) + " pixels; OpenEXR images up to " +
                std::to_string(kMaxSide) + " px a side are read (a truncated or corrupt header?)";
      return DeclaredSize{};
    }
    found = DeclaredSize{static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h)};
  }
  return DeclaredSize{};  // cut short
}

}  // namespace

bool is_exr_path(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".exr";
}

// OpenCV decodes OpenEXR only when OPENCV_IO_ENABLE_OPENEXR is set, which it reads once, at its
// first EXR call: so set before any. setenv beside getenv in other threads is a race: the tool
// calls this at its start, the loader and the scan writer before their threads start, and the
// readers call it again (a no-op then).
void prepare_exr_codec() {
  static std::once_flag once;
  std::call_once(once, [] { setenv("OPENCV_IO_ENABLE_OPENEXR", "1", 1); });
}

cv::Mat read_image(const std::filesystem::path& path, ImageMode mode, const std::string& what) {
  std::error_code ec;
  KP_REQUIRE(std::filesystem::is_regular_file(path, ec), path.string(), ": cannot read ", what,
             " (missing or not a file)");
  // Only the formats a scan, a texture or a depth image comes in, each with its declared size
  // checked before OpenCV allocates for it (its other decoders would allocate what any header says).
  std::ifstream in(path, std::ios::binary);
  std::string head(24, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(std::max<std::streamsize>(in.gcount(), 0)));
  in.clear();
  std::optional<DeclaredSize> size = png_size(head);
  if (!size) size = jpeg_size(in);
  // OpenEXR for images read unchanged only (depth): colour and grey images are PNG or JPEG.
  std::string exr_problem;
  if (!size && mode == ImageMode::unchanged) {
    in.clear();
    size = exr_size(in, exr_problem);
    if (size) prepare_exr_codec();
  }
  KP_REQUIRE(exr_problem.empty(), path.string(), ": cannot read ", what, " (", exr_problem, ")");
  KP_REQUIRE(size, path.string(), ": cannot read ", what,
             mode == ImageMode::unchanged ? " (not a PNG, JPEG or OpenEXR file)" : " (not a PNG or JPEG file)");
  const auto [w, h] = *size;
  KP_REQUIRE(w > 0 && h > 0, path.string(), ": cannot read ", what, " (no image size in its header: truncated?)");
  // In 64 bits unsigned: two 32-bit sizes cannot overflow it.
  KP_REQUIRE(std::uint64_t{w} * h <= std::uint64_t{kMaxImagePixels}, path.string(), ": ", what, " declares ", w, "x", h,
             " pixels; images up to ", kMaxImagePixels, " pixels are read (a truncated or corrupt header?)");
  const int flags = mode == ImageMode::color  ? cv::IMREAD_COLOR
                    : mode == ImageMode::gray ? cv::IMREAD_GRAYSCALE
                                              : cv::IMREAD_UNCHANGED;
  cv::Mat m;
  try {
    m = cv::imread(path.string(), flags);
  } catch (const cv::Exception& e) {
    throw Error(detail::concat(path.string(), ": cannot read ", what, " (", e.what(), ")"));
  }
  KP_REQUIRE(!m.empty(), path.string(), ": cannot read ", what, " (truncated or not an image)");
  return m;
}

std::string png_file_problem(const std::filesystem::path& path, int width, int height) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "cannot be opened";
  std::string head(24, '\0');
  in.read(head.data(), 24);
  head.resize(static_cast<std::size_t>(in.gcount()));
  const auto size = png_size(head);
  if (!size) return "not a PNG file";
  if (static_cast<int>(size->width) != width || static_cast<int>(size->height) != height)
    return detail::concat(size->width, "x", size->height, ", not the ", width, "x", height, " of data_params.pbtxt");
  // The last chunk of every PNG: length 0, type IEND, its fixed CRC.
  static const std::string kEnd("\0\0\0\0IEND\xae\x42\x60\x82", 12);
  in.clear();
  in.seekg(-12, std::ios::end);
  std::string tail(12, '\0');
  if (!in.read(tail.data(), 12) || tail != kEnd) return "cut short (it does not end with the IEND chunk)";
  return "";
}

}  // namespace kp
