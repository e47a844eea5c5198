// The learning curve of a training run, drawn from its train_log.jsonl: training loss, and on
// the validation data the 3D MAE, the image (UV) error and the disparity error against the step,
// each with the predict-the-mean baseline as a grey line and the best checkpoint marked; data
// watched with --watch (real frames, say) as a red line beside validation's 3D MAE.
#pragma once

#include <filesystem>

namespace kp::app {

// Writes the PNG (whole or not at all); returns false when the log holds nothing to draw yet.
bool plot_learning_curve(const std::filesystem::path& train_log, const std::filesystem::path& png);

}  // namespace kp::app
