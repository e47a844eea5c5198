// Reading an image file for every part of the project (TOD frames, scans, textures, depth,
// predict's inputs): one place that checks the file, accepts PNG, JPEG and OpenEXR (the dataset's
// depth images) only, bounds the size their header declares before anything is decoded, and turns
// every decoder failure into a kp::Error naming the file.
#pragma once

#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>

namespace kp {

enum class ImageMode { color, gray, unchanged };

// Images larger than this (width x height) are refused before decoding: 64 Mpx, 8x a 4K frame.
inline constexpr std::int64_t kMaxImagePixels = std::int64_t{1} << 26;

// `what` says what the image is for ("the left image", "the texture image") in the message.
// OpenEXR is read with ImageMode::unchanged only (depth images); colour and grey images are PNG or JPEG.
cv::Mat read_image(const std::filesystem::path& path, ImageMode mode, const std::string& what);

// Whether a path names an OpenEXR file (by its extension), and the codec switched on (OpenCV keeps
// it off unless asked): call before threads start that read or write one (it sets an environment
// variable); reading and writing call it too.
bool is_exr_path(const std::filesystem::path& path);
void prepare_exr_codec();

// Without decoding (so a dataset of thousands of frames is checked in a moment): what is wrong
// with a PNG file, or "" when nothing is: not a PNG, a size other than width x height, or cut
// short (no IEND chunk at its end, as a copy or a write killed midway leaves it).
std::string png_file_problem(const std::filesystem::path& path, int width, int height);

}  // namespace kp
