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
  // The registered depth (NNNNNN_Do.exr or NNNNNN_Dt.exr) in the left model image (CV_32F metres,
  // 0 = no return; resized with the nearest pixel, so that no value mixes two surfaces): loaded
  // only for a network that reads depth (ModelConfig::reads_depth); else empty.
  cv::Mat depth;
  std::size_t bytes() const {
    std::size_t b = 0;
    for (const cv::Mat* m : {&left, &right, &free_left, &free_right, &mask, &depth}) b += m->total() * m->elemSize();
    return b;
  }
};

// What load_model_frame loads beside the images and labels.
struct FrameParts {
  bool mask = false;                 // the object's mask (require_mask first)
  std::optional<DepthSource> depth;  // this registered depth (require_depth first)
};

// Throws, naming the folder and the file, when the frame has no NNNNNN_mask.png (what the finder's
// mask target, find_target: mask, trains towards).
void require_mask(const Sequence& seq, const Frame& frame);
// The pixels of `depth` (CV_32F metres, 0 = none; an image of `camera`) that land in the left crop
// `crop` of a view whose camera is `view`, `to_view` taking `camera`'s frame to the view's (a
// rotation or mirroring of training; identity for none): each back-projected, moved and projected,
// as points of the view's camera (metres) with their crop pixels (row * width + column). `count`
// of them drawn without repeats, repeated in turn when fewer (as DenseFusion pads), none where
// `occluder` (CV_8U of the crop, non-zero inside; or empty) lies; none at all when no pixel lands.
inline constexpr std::uint64_t kEvalPointSeed = 1;
struct CropPoints {
  std::vector<Eigen::Vector3f> points;
  std::vector<int> pixels;
};
CropPoints crop_depth_points(const cv::Mat& depth, const CameraModel& camera, const Eigen::Matrix4d& to_view,
                             const CameraModel& view, const CropWindow& crop, const cv::Mat& occluder, int count,
                             std::mt19937_64& rng);

// Throws, naming the file, when the frame has no registered depth of this source (what a network
// that reads depth, network: densefusion, needs for every frame).
void require_depth(const Sequence& seq, const Frame& frame, DepthSource source);
ModelFrame load_model_frame(const Sequence& seq, const Frame& frame, const ModelCamera& model,
                            const FrameParts& parts = {});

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
  // With the frame's depth and points asked for: `points` of it inside the left crop, drawn
  // without repeats (repeated in turn when the crop has fewer; none where the occluder lies), each
  // in the (augmented) left camera's frame, metres, with its crop pixel (row * width + column).
  // A crop with no depth at all gives no sample (dropped, as the edge rule drops one).
  std::vector<Eigen::Vector3f> points;
  std::vector<int> point_pixels;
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

// points: depth points per sample (frames with depth only; 0: none).
SampleResult make_training_sample(const ModelFrame& frame, const AugmentConfig& aug, const CropSpec& crop,
                                  std::uint64_t seed, int points = 0);
// Evaluation: crop at the labelled centroid, no dither, no augmentation (as the paper evaluates).
// mirror: the pair mirrored as training mirrors it (left and right swapped, both flipped) and
// cropped at the mirrored centroid, for test-time mirroring. The points are drawn with one fixed
// seed (kEvalPointSeed, prediction's too): the same ones every evaluation.
SampleResult make_eval_sample(const ModelFrame& frame, const CropSpec& crop, bool mirror = false, int points = 0);

CropSpec crop_spec(const ModelConfig& m);

}  // namespace kp::tod
