// Step 2, select: the views to click, by farthest-point sampling over the posed frames' camera
// positions (wide baselines triangulate best), with small previews to click on.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "labeling/detect.h"

namespace kp::label {

// `count` posed frames, the first the one nearest the centre of all camera positions.
std::vector<std::string> select_views(const DetectReport& poses, int count);

// Writes <dir>/NNNNNN.png, the left images of `views` scaled to `width` px with the frame id.
void write_previews(const ScanInput& scan, const std::vector<std::string>& views, const std::filesystem::path& dir,
                    int width = 640);

}  // namespace kp::label
