// The picture of a prediction: the crop, the predicted keypoints with their camera-frame
// coordinates, the labels when known, and the CAD surface under the fitted pose.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "keypose/predict.h"

namespace kp::app {

// The left image with the crop (green), the box it was centred on (blue, when given), the
// predicted keypoints (numbered circles), the labelled ones (white crosses, when known) and, with
// a pose, the CAD surface points projected; beside it a panel with the crop area enlarged to the
// image's height and each keypoint's camera-frame XYZ and disparity (every text inside the
// picture).
cv::Mat draw_prediction(const PredictRequest& req, const Prediction& p, const CadModel* cad,
                        const std::vector<Eigen::Vector2d>& labelled = {},
                        const std::optional<cv::Rect2d>& box = std::nullopt);

}  // namespace kp::app
