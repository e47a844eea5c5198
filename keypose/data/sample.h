// One network input: the two crops of a frame with their labels and targets, built from a frame
// in the model camera. Training samples are augmented (keypose/data/augment.h) from a seed, so a
// seed always gives the same sample.
#pragma once

#include <cstdint>
#include <optional>
#include <random>
#include <string>

#include "keypose/data/augment.h"
#include "keypose/data/config.h"
#include "keypose/data/crop.h"
#include "keypose/data/model_camera.h"
#include "keypose/data/targets.h"

namespace kp::tod {

// A frame in the model camera: its images and its left labels (the kp_target view and the other
// views of its proj_targets).
struct ModelFrame {
  std::string source;   // "<object>/<sequence>/<frame id>"
  cv::Mat left, right;  // BGR, model camera size
  View left_view;
  std::vector<View> proj;
  bool mirrored = false;
  // The frame's object-free twin in the model camera (tod::load_object_free_images), empty when it
  // has none: negative crops are taken from it at the object's own place.
  cv::Mat free_left, free_right;
  // The object's pixels in the left model image (CV_8U, 255 where NNNNNN_mask.png is non-zero, soft
  // at the edges after the resize to the model camera): loaded only when asked for (the finder
  // trained towards the mask, ModelConfig::trains_find_mask); else empty.
  cv::Mat mask;
  std::size_t bytes() const {
    std::size_t b = 0;
    for (const cv::Mat* m : {&left, &right, &free_left, &free_right, &mask}) b += m->total() * m->elemSize();
    return b;
  }
};

// Throws, naming the folder and the file, when the frame has no NNNNNN_mask.png (what the finder's
// mask target, find_target: mask, trains towards).
void require_mask(const Sequence& seq, const Frame& frame);
// with_mask: the frame's mask too (require_mask first).
ModelFrame load_model_frame(const Sequence& seq, const Frame& frame, const ModelCamera& model, bool with_mask = false);

struct Sample {
  std::string source;
  cv::Mat left, right;  // crops, BGR
  CropWindow crop;
  View left_view;  // after augmentation
  std::vector<View> proj;
  bool mirrored = false;
  // A crop without the object (AugmentConfig::negative_crops): placed away from it, or at its
  // place in the frame's object-free twin (half of them where the frame has one); every keypoint
  // marked invisible (only the finder's loss sees it).
  bool negative = false;
  bool twin = false;  // the negative crop is the object-free twin's
  // The object's pixels in the left crop (CV_32F, 0..1; zero under the occluder and in a twin's
  // crop), when the frame has its mask (ModelFrame::mask): the finder's mask target. Else empty.
  cv::Mat mask;
  SampleTargets targets;
};

struct SampleResult {
  std::optional<Sample> sample;
  std::string dropped;  // why there is no sample (the edge rule)
};

// A crop window of `spec` inside a width x height image whose left crop holds none of the view's
// keypoints (4 px clear of them), drawn uniformly; none when 32 draws find none.
std::optional<CropWindow> crop_away_from(const View& view, const CropSpec& spec, int width, int height,
                                         std::mt19937_64& rng);

SampleResult make_training_sample(const ModelFrame& frame, const AugmentConfig& aug, const CropSpec& crop,
                                  std::uint64_t seed);
// Evaluation: crop at the labelled centroid, no dither, no augmentation (as the paper evaluates).
// mirror: the pair mirrored as training mirrors it (left and right swapped, both flipped) and
// cropped at the mirrored centroid, for test-time mirroring.
SampleResult make_eval_sample(const ModelFrame& frame, const CropSpec& crop, bool mirror = false);

CropSpec crop_spec(const ModelConfig& m);

}  // namespace kp::tod
