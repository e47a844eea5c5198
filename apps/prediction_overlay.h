// The picture of a prediction: the crop, the predicted keypoints with their camera-frame
// coordinates, the labels when known, and the CAD surface under the fitted pose.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "keypose/predict.h"

namespace kp::app {

// The left image with the crop, the predicted keypoints (numbered), the labelled ones (white
// crosses, when known) and, with a pose, the CAD surface points projected; an enlarged copy of
// the crop area in the top-left corner when the object is small in the frame.
cv::Mat draw_prediction(const PredictRequest& req, const Prediction& p, const CadModel* cad,
                        const std::vector<Eigen::Vector2d>& labelled = {});

}  // namespace kp::app
