// Finding the object in a stereo pair without a box, as the paper suggests ("the UV heatmap" of
// the early-fusion network itself): one pass of the network over the whole model-camera pair (the
// right image moved by the crop offset, as in a crop), each keypoint's probability logits taken
// to a softmax over the whole image, and the object placed where a crop would hold the most of
// every keypoint's probability. The found centre is then the keypoints' expected centroid inside
// that crop (a few mean-shift steps), where keypose predict crops as it does for a given centre.
//
// Why this and not a grid of crops: one pass over the image is the grid's work without its
// overlaps (a crop-sized grid with the 2 x 20 px dither the network was trained for would be
// 40-80 crops), and the logits are the ones those crops' own heads give (bar the crop borders).
//
// "Not found": a pair is found where the best crop's share of the probability (score, 0..1, the
// mean over keypoints) reaches FindOptions::min_score; a flat map (nothing keypoint-like) gives
// the crop's share of the pixels.
//
// What it does with the CPU recipe's models, measured (BENCHMARKS.md, "Finding the object without
// a box"): it does not find the object yet. Their whole-image maps peak on content no training
// crop holds (every crop has the object at one place), and the softmax leaves the logits' level
// free, so object-free pairs score as high as others: the search needs a model trained for it
// (crops away from the object, a loss on the logits' level). The search itself is tested on maps
// and on a model whose logits are set by hand.
#pragma once

#include <opencv2/core.hpp>
#include <span>
#include <vector>

#include "keypose/data/model_camera.h"
#include "keypose/model.h"
#include "keypose/predict.h"

namespace kp {

struct FindOptions {
  // The score a found object needs: the share of each keypoint's probability (mean over the
  // keypoints) inside its crop. BENCHMARKS.md "Finding the object" measures what it separates.
  double min_score = 0.5;
  // Every object at or above min_score (each crop's probability taken away before the next is
  // looked for), not only the best; at most max_objects.
  bool all = false;
  int max_objects = 8;
};

struct FoundObject {
  Eigen::Vector2d center{0, 0};        // left image, original px: where predict crops
  Eigen::Vector2d center_model{0, 0};  // the model image
  double score = 0;                    // 0..1, above
};

struct PairSearch {
  // The objects found (best first); empty: not found.
  std::vector<FoundObject> found;
  // The best place even when it is under min_score (what "not found" turned down).
  FoundObject best;
  // The keypoints' probability summed over the keypoints, on the left model image (CV_32F,
  // zero where the search does not reach: the crop offset's strip on the left): the overlay's heat map.
  cv::Mat heat;
  tod::ResizePlan plan;
  double device_ms = 0;  // this pair's share of the search pass
};

// Searches each pair (PredictRequest::center is ignored). Pairs whose model images have one size
// go through the network together. Throws for a model without the integral head.
std::vector<PairSearch> search_pairs(Context& ctx, KeyPoseModel& model, const tod::ModelCamera& model_camera,
                                     std::span<const PredictRequest> pairs, const FindOptions& options);

// The search on probability maps already computed (what search_pairs does after the network):
// logits [K, H, W] of the search image (model image columns offset.. for the left one), scored
// for crops of `spec` in a model image of width x height. Exposed for its tests.
PairSearch search_logits(const float* logits, int num_kp, int search_width, int search_height, const ModelSpec& spec,
                         int image_width, const FindOptions& options);

// The pairs searched, then each found object predicted as keypose predict does at a given centre
// (predict_batch_checked): the library's and the command line's stereo-only prediction.
struct PairFinding {
  PairSearch search;
  std::vector<Prediction> predictions;  // one per found object, in its order
};
std::vector<PairFinding> find_and_predict(Context& ctx, KeyPoseModel& model, const tod::ModelCamera& model_camera,
                                          std::span<const PredictRequest> pairs, const FindOptions& options,
                                          const std::vector<int>& sym, const CadModel* cad,
                                          const FamiliarityModel* familiarity, bool mirror_average);

}  // namespace kp
