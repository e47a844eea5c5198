// The evaluation's picture: the cumulative distribution of 3D keypoint errors over 0-10 cm (the
// curve whose area is the AUC), one curve per object and overall, with the predict-the-mean
// baseline's overall curve in grey when given.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "keypose/evaluate.h"

namespace kp::app {

void plot_error_curves(const EvalReport& r, const std::filesystem::path& png, const EvalReport* baseline = nullptr);

// Several models' overall curves in one picture (keypose ablate: one per variant, its seeds'
// errors pooled), each named in the legend with its MAE and 90th percentile; the baseline's in grey.
struct NamedErrors {
  std::string name;
  std::vector<double> errors_mm;
};
void plot_compared_error_curves(const std::vector<NamedErrors>& curves, const std::string& title,
                                const std::filesystem::path& png, const NamedErrors* baseline = nullptr);

}  // namespace kp::app
