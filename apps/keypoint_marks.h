// Numbered keypoint marks that stay readable: each number beside its circle on the side away from
// the other keypoints (neighbours' numbers do not overlap), and text kept inside the picture.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace kp::app {

// The colour of keypoint i in every picture.
cv::Scalar keypoint_colour(std::size_t i);

// Outlined text (scale 0.5), moved left, right, up or down as needed to stay inside `img`.
void put_text_inside(cv::Mat& img, const std::string& text, cv::Point2d at, const cv::Scalar& colour);

// Circles of `radius` at `points`, numbered 0, 1, ... away from the points' centroid.
void draw_numbered_points(cv::Mat& img, const std::vector<cv::Point2d>& points, double radius);

}  // namespace kp::app
