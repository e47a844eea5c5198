// The evaluation's picture: the cumulative distribution of 3D keypoint errors over 0-10 cm (the
// curve whose area is the AUC), one curve per object and overall, with the predict-the-mean
// baseline's overall curve in grey when given.
#pragma once

#include <filesystem>

#include "keypose/evaluate.h"

namespace kp::app {

void plot_error_curves(const EvalReport& r, const std::filesystem::path& png, const EvalReport* baseline = nullptr);

}  // namespace kp::app
