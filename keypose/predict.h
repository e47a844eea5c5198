// Prediction on a stereo pair from any camera: the images are taken to the model camera, cropped
// around the given object centre (or box centre), run through the network, and the keypoints
// come back as (u, v, disparity) in the original image, camera-frame XYZ, and optionally the
// object's 6D pose from its CAD keypoints.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <span>
#include <vector>

#include "keypose/data/cad.h"
#include "keypose/data/crop.h"
#include "keypose/data/model_camera.h"
#include "keypose/familiarity.h"
#include "keypose/model.h"
#include "keypose/network.h"

namespace kp {

struct PredictRequest {
  cv::Mat left, right;           // original images (BGR)
  tod::CameraModel camera;       // their camera (data_params.pbtxt)
  Eigen::Vector2d center{0, 0};  // object centre in the left image, original pixels
  // The depth registered with the left image (CV_32F metres, 0 = no return), for a network that
  // reads depth (network: densefusion; keypose predict --depth); else empty.
  cv::Mat depth;
};

struct KeypointPrediction {
  Eigen::Vector3d uvd_image;  // original image: u, v, disparity (px)
  Eigen::Vector3d uvd_model;  // model camera image
  Eigen::Vector3d xyz;        // left camera frame, metres
  // The integral head's confidence: the spread of its probability map about (u, v), the root
  // mean square distance in original-image pixels (small: a sharp peak). Absent for the
  // regression head, which gives none.
  std::optional<double> spread_px;
};

struct Prediction {
  std::vector<KeypointPrediction> keypoints;
  tod::CropWindow crop;      // in the model image
  cv::Rect2d crop_in_image;  // the left crop in original pixels
  double device_ms = 0;      // the forward pass on the device (both, with the mirror image)
  std::optional<Pose> pose;
  // How like the model's training crops this crop is (keypose/familiarity.h); with a check only.
  std::optional<FamiliarityScore> familiarity;
  bool mirror_averaged = false;  // averaged with the mirror image's prediction (test-time mirroring)
};

// What the network saw and gave (keypose predict --save-tensors, to check an exported model
// against this one): the input planes [n, 6, H, W] and the normalised uvd [n, K, 3], appended
// batch after batch.
struct NetworkTensors {
  std::int64_t samples = 0;
  std::vector<float> input, uvd;
};

// Throws naming the problem when the pair's images are missing, not 8-bit colour, of two sizes,
// or not the size its camera describes.
void check_pair_images(const PredictRequest& request);

// A left crop of the model image, in the original image's pixels (Prediction::crop_in_image).
cv::Rect2d crop_in_image(const tod::CropWindow& crop, const tod::ResizePlan& plan);

// Box x, y, w, h (original pixels) -> its centre.
Eigen::Vector2d box_center(double x, double y, double w, double h);

Prediction predict(Context& ctx, KeypointNetwork& model, const tod::ModelCamera& model_camera,
                   const PredictRequest& req, const CadModel* cad = nullptr);
// Several crops (of one stereo pair or of many) in one forward pass; the results are those of
// predict() on each (inference batch norm does not mix samples). device_ms is the whole pass's.
std::vector<Prediction> predict_batch(Context& ctx, KeypointNetwork& model, const tod::ModelCamera& model_camera,
                                      std::span<const PredictRequest> requests, const CadModel* cad = nullptr,
                                      NetworkTensors* tensors = nullptr);

// Whether the request's crop (and the right one, `crop_offset` further left) lies inside its
// image taken to the model camera; predict throws for one that does not.
bool crop_fits(const tod::ModelCamera& model_camera, const ModelSpec& spec, const PredictRequest& request);

// Each request predicted on its pair and on its mirror image (the pair swapped and flipped, the
// crop at the mirror of its centre at the object's predicted disparity).
struct TwoWayPredictions {
  std::vector<Prediction> plain;
  // The mirror image's keypoints taken back to the original image, in the order of the
  // symmetric keypoints `sym` (the config's) closest to the plain ones; empty where the mirror
  // image's crop leaves the image (that request has the plain pass only).
  std::vector<std::vector<KeypointPrediction>> mirrored;
  std::vector<FamiliarityMeasure> measures;  // the plain pass's layer means, the mirror disagreement
};
TwoWayPredictions predict_two_ways(Context& ctx, KeypointNetwork& model, const tod::ModelCamera& model_camera,
                                   std::span<const PredictRequest> requests, const std::vector<int>& sym,
                                   const CadModel* cad = nullptr);

// predict_batch with what needs the mirror image: with `familiarity`, each prediction's score
// against the training crops; with `mirror_average` (keypose predict --mirror-average),
// test-time mirroring: the plain and the mirrored keypoints averaged in the image's (u, v, d),
// the pose fitted to the mean. Twice the forward passes; device_ms is both. Without either, one
// pass (predict_batch).
std::vector<Prediction> predict_batch_checked(Context& ctx, KeypointNetwork& model,
                                              const tod::ModelCamera& model_camera,
                                              std::span<const PredictRequest> requests, const std::vector<int>& sym,
                                              const CadModel* cad, const FamiliarityModel* familiarity,
                                              bool mirror_average);

}  // namespace kp
