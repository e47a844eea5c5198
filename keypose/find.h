// Finding the object in a stereo pair without a box: one pass of the network over the whole
// model-camera pair (the right image moved by the crop offset, as in a crop) gives the finder's
// map (KeyPoseModel::search_map: a head of its own beside the keypoints', trained with the crops
// to peak at the keypoints' centroid and to stay at zero in crops away from the object, loss_find
// and negative_crops; or, find_target: mask, to mark the object's pixels, whose blob around the
// peak then gives the centre). The object is where the map peaks; the crop is placed there, the keypoints
// predicted, and the crop moved to their centroid and predicted again (FindOptions::refine), so
// that the found centre is as good as the keypoints, not as the map.
//
// Why this and not a grid of crops scored by the keypoint head's own confidence: one pass over the
// image is the grid's work without its overlaps (a crop-sized grid with the 2 x 20 px dither the
// network was trained for would be 40-80 crops); and the keypoint head cannot say "not here" (its
// softmax leaves the logits' level free, and no training crop shows it a place without the
// object), measured in BENCHMARKS.md "Finding the object without a box".
//
// "Not found": the map's peak (1 at a trained object's centre, 0 away from objects) under
// FindOptions::min_score.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <span>
#include <vector>

#include "keypose/data/model_camera.h"
#include "keypose/model.h"
#include "keypose/predict.h"

namespace kp {

struct FindOptions {
  // The peak a found object needs: the finder's map is trained to 1 at an object's centre and 0
  // away from objects. BENCHMARKS.md "Finding the object" measures what it separates.
  double min_score = 0.5;
  // Every peak at or above min_score, not only the best (each found one's surroundings, a disc of
  // a quarter of the crop's smaller side or 3 sigma of the trained peak, taken away before the
  // next is looked for); at most max_objects.
  bool all = false;
  int max_objects = 8;
  // Times the crop is moved to the predicted keypoints' centroid and predicted again (find_and_predict).
  int refine = 1;
};

struct FoundObject {
  Eigen::Vector2d center{0, 0};        // left image, original px: where predict crops
  Eigen::Vector2d center_model{0, 0};  // the model image
  Eigen::Vector2d peak_model{0, 0};    // the map's peak there: the centre before FindOptions::refine
  double score = 0;                    // the map's peak (min_score)
};

struct PairSearch {
  // The objects found (best first); empty: not found.
  std::vector<FoundObject> found;
  // The best place even when it is under min_score (what "not found" turned down).
  FoundObject best;
  // The finder's map on the left model image (CV_32F, zero where the search does not reach: the
  // crop offset's strip on the left): the overlay's heat map.
  cv::Mat heat;
  tod::ResizePlan plan;
  double device_ms = 0;  // this pair's share of the search pass
};

// Where a crop of `spec` can be centred in a model image of width x height, as a window of the
// search image (x = u - crop_offset): what KeyPoseModel::search_map computes.
ops::Window search_window(const ModelSpec& spec, int width, int height);

// Searches each pair (PredictRequest::center is ignored). Pairs whose model images have one size
// go through the network together. Throws for a model without the finder's head. The found
// centres are the map's peaks (find_and_predict refines them).
std::vector<PairSearch> search_pairs(Context& ctx, KeyPoseModel& model, const tod::ModelCamera& model_camera,
                                     std::span<const PredictRequest> pairs, const FindOptions& options);

// The search on a finder's map already computed (what search_pairs does after the network): map
// [H, W] of the search image (model image columns offset.. for the left one), or only its window
// `window` ([window.h, window.w], as KeyPoseModel::search_map gives it; zero elsewhere), for crops
// of `spec` in a model image of width x height. Exposed for its tests.
PairSearch search_map(const float* map, int search_width, int search_height, const ModelSpec& spec, int image_width,
                      const FindOptions& options, const std::optional<ops::Window>& window = std::nullopt);

// The pairs searched, then each found object predicted as keypose predict does at a given centre
// (predict_batch_checked), the crop moved to the predicted keypoints' centroid and predicted
// again options.refine times (FoundObject::center is where the last crop was): the library's and
// the command line's stereo-only prediction.
struct PairFinding {
  PairSearch search;
  std::vector<Prediction> predictions;  // one per found object, in its order
};
std::vector<PairFinding> find_and_predict(Context& ctx, KeyPoseModel& model, const tod::ModelCamera& model_camera,
                                          std::span<const PredictRequest> pairs, const FindOptions& options,
                                          const std::vector<int>& sym, const CadModel* cad,
                                          const FamiliarityModel* familiarity, bool mirror_average);

}  // namespace kp
