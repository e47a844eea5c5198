// The familiarity check over a dataset's frames: calibrating a model on its training frames
// (keypose train, keypose calibrate) and scoring held-out ones (keypose eval), every frame's crop
// at its labelled centroid, as eval places it.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "keypose/predict.h"

namespace kp {

struct FrameFamiliarity {
  std::string source;  // object/sequence/frame
  FamiliarityMeasure measure;
};

// Up to `max_frames` labelled frames of `data`, spread evenly, predicted both ways (plain and
// mirrored) `batch` at a time, the images of one batch only held at a time. Frames whose crop
// leaves the image are left out. progress(done, total) after each batch.
std::vector<FrameFamiliarity> measure_frames(Context& ctx, KeyPoseModel& model, const tod::ModelCamera& model_camera,
                                             const std::vector<int>& sym, const tod::Dataset& data,
                                             std::size_t max_frames, int batch,
                                             const std::function<void(std::size_t, std::size_t)>& progress = {});

// The check fitted to the model's own training frames (FamiliarityModel::fit), 512 of them at
// most, for the checkpoint of `step`.
FamiliarityModel calibrate_familiarity(Context& ctx, KeyPoseModel& model, const tod::ModelCamera& model_camera,
                                       const std::vector<int>& sym, const tod::Dataset& training, std::int64_t step,
                                       int batch, const std::function<void(std::size_t, std::size_t)>& progress = {});

}  // namespace kp
