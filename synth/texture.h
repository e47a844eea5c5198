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

// A width x height BGR texture. `name` is one of texture_names() or a path to an image file
// (resized to fill). Throws kp::Error for an unknown name or an unreadable file.
cv::Mat make_texture(const std::string& name, int width, int height, std::uint64_t seed);

}  // namespace kp::synth
