// The picture of a search (keypose predict without a box): the finder's map over the whole pair,
// drawn faintly over the left image, and every crop it chose.
#pragma once

#include <opencv2/core.hpp>

#include "keypose/find.h"

namespace kp::app {

// The left image with the finder's map blended in (brighter towards 1, the trained peak)
// and each found object's crop (green), or the best place's crop in red with "not found" when
// nothing reached min_score. draw_prediction draws the keypoints over it.
cv::Mat draw_search(const PredictRequest& pair, const PairSearch& search, const ModelSpec& spec, double min_score);

}  // namespace kp::app
