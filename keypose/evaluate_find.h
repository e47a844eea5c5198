// keypose eval --find: the paper's metrics with the crops placed by the finder (keypose/find.h)
// instead of the labels, and the finder's own numbers: the share of frames where the object was
// found, how far the found centre lies from the labelled centroid (model-camera px), and the
// false finds on the object-free frames of the sequences (<sequence>/object_free/, keypose synth
// --object-free-frames) where there are some.
#pragma once

#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "keypose/evaluate.h"
#include "keypose/find.h"

namespace kp {

struct FindReport {
  EvalReport eval;                  // the found crops scored: the frames found (one crop each, the best)
  int frames = 0;                   // labelled frames searched
  std::vector<std::string> missed;  // labelled frames where nothing was found
  // Per frame found: the found centre's distance from the labelled centroid (model image px).
  std::vector<double> center_px;
  double center_median_px = 0, center_p95_px = 0, within_10px = 0;  // share of found frames within 10 px
  // The same for the map's peak, before the crop is moved to the predicted keypoints (FindOptions::refine).
  std::vector<double> peak_px;
  double peak_median_px = 0, peak_within_10px = 0;
  int object_free = 0;                   // object-free frames searched
  std::vector<std::string> false_finds;  // of them, where something was found
  // The best place's score (found or not) per labelled and per object-free frame: what separates
  // the two, to choose FindOptions::min_score by.
  std::vector<double> scores, object_free_scores;
  double ms_per_frame = 0;  // the search pass's device time per frame
  double found_share() const { return frames ? 1.0 - static_cast<double>(missed.size()) / frames : 0; }
  double false_find_share() const { return object_free ? static_cast<double>(false_finds.size()) / object_free : 0; }
};

// Searches every labelled frame of `data` but those in `skip` (sources "<object>/<sequence>/<frame>":
// the frames the edge rule left out of the labelled-crop evaluation, so that both score the same
// frames), predicts at the best find, and searches the object-free frames beside them.
FindReport evaluate_found(Context& ctx, KeyPoseModel& model, const tod::Dataset& data, const TrainConfig& config,
                          int batch_size, const FindOptions& options, const std::set<std::string>& skip,
                          const BatchCallback& progress = {});

nlohmann::json find_report_json(const FindReport& r);

}  // namespace kp
