// A stereo scan to label: a folder of rectified pairs NNNNNN_L.png / NNNNNN_R.png and the
// camera's data_params.pbtxt (TOD's format; labels, if any, are ignored).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "keypose/data/geometry.h"

namespace kp::label {

namespace fs = std::filesystem;

struct ScanFrame {
  std::string id;
  fs::path left, right;
};

struct ScanInput {
  fs::path dir;
  tod::CameraModel camera;
  std::vector<ScanFrame> frames;
  const ScanFrame* find(const std::string& id) const;
};

ScanInput read_scan(const fs::path& dir);

}  // namespace kp::label
