// Textures for the board's printed middle (and held-out ones for test splits): procedural
// patterns by name, or any image file. Deterministic for a seed.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace kp::synth {

// Names make_texture knows: "pebbles", "wood", "fabric", "noise", "checker", "stripes", "blobs".
// Each is a family: its parameters (colours, scales, angles) are drawn from the seed.
const std::vector<std::string>& texture_names();

// A mat's tone over its pattern: blended towards a flat colour, as a faded print or a dark cloth
// shows its pattern faintly. Contrast 1 keeps the pattern as made.
struct MatTone {
  double contrast = 1;             // 0..1: the share of the pattern kept
  cv::Vec3d level{128, 128, 128};  // BGR, 0..255: the colour it fades towards
};

// A width x height BGR texture. `name` is one of texture_names() or a path to an image file
// (resized to fill), in `tone`. Throws kp::Error for an unknown name or an unreadable file.
cv::Mat make_texture(const std::string& name, int width, int height, std::uint64_t seed, const MatTone& tone = {});

}  // namespace kp::synth
