// Prediction on a stereo pair from any camera: the images are taken to the model camera, cropped
// around the given object centre (or box centre), run through the network, and the keypoints
// come back as (u, v, disparity) in the original image, camera-frame XYZ, and optionally the
// object's 6D pose from its CAD keypoints.
#pragma once

#include <opencv2/core.hpp>
#include <optional>

#include "keypose/data/cad.h"
#include "keypose/data/crop.h"
#include "keypose/model.h"

namespace kp {

struct PredictRequest {
  cv::Mat left, right;           // original images (BGR)
  tod::CameraModel camera;       // their camera (data_params.pbtxt)
  Eigen::Vector2d center{0, 0};  // object centre in the left image, original pixels
};

struct KeypointPrediction {
  Eigen::Vector3d uvd_image;  // original image: u, v, disparity (px)
  Eigen::Vector3d uvd_model;  // model camera image
  Eigen::Vector3d xyz;        // left camera frame, metres
};

struct Prediction {
  std::vector<KeypointPrediction> keypoints;
  tod::CropWindow crop;      // in the model image
  cv::Rect2d crop_in_image;  // the left crop in original pixels
  double device_ms = 0;      // the forward pass on the device
  std::optional<Pose> pose;
};

// Box x, y, w, h (original pixels) -> its centre.
Eigen::Vector2d box_center(double x, double y, double w, double h);

Prediction predict(Context& ctx, KeyPoseModel& model, const tod::ModelCamera& model_camera, const PredictRequest& req,
                   const CadModel* cad = nullptr);

}  // namespace kp
