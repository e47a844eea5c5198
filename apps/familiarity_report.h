// The familiarity check as the tool shows it: predict's and eval's warning line and JSON, and the
// calibration keypose train and keypose calibrate write into a model folder.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "apps/progress.h"
#include "engine/context.h"
#include "keypose/data/tod_io.h"
#include "keypose/familiarity.h"

namespace kp::app {

// "unlike the training data (trunk features 1.9 x their limit, mirror disagreement 0.7 x): ..."
std::string familiarity_warning(const FamiliarityScore& s);
nlohmann::json familiarity_json(const FamiliarityScore& s);

// Fits the check of the model in `model_dir` to `training`'s frames and writes its
// familiarity.json; says so on `progress`. A dataset with too few usable frames is a note, not
// an error (the model works without the check): false then.
bool calibrate_model_folder(Context& ctx, const std::filesystem::path& model_dir, const tod::Dataset& training,
                            int batch, Progress& progress);

}  // namespace kp::app
