// The model camera: every image is resized so that fx becomes 400 and the image 756x424 (the
// reference's setting), whatever camera took it. Scale s = 400 / fx; images are resized by s
// with area averaging, then the leftover border (when over 1.5 px) is cropped evenly, in whole
// pixels. With pixel centres at integer coordinates, OpenCV's resize maps u to (u + 0.5)s - 0.5,
// so every image coordinate becomes
//     u' = (u + 0.5) s - 0.5 - crop_x,   v' = (v + 0.5) s - 0.5 - crop_y,
// cx and cy likewise; fx and fy are multiplied by s; depth z and the baseline are unchanged.
#pragma once

#include <opencv2/core.hpp>

#include "keypose/data/tod_io.h"

namespace kp::tod {

struct ModelCamera {
  int width = 756;
  int height = 424;
  double fx = 400;
};

struct ResizePlan {
  double scale = 1;                         // s
  int scaled_width = 0, scaled_height = 0;  // the image after resizing, before cropping
  int crop_x = 0, crop_y = 0;               // whole pixels cut on the left and top
  int width = 0, height = 0;                // the model image

  double u(double u_orig) const { return (u_orig + 0.5) * scale - 0.5 - crop_x; }
  double v(double v_orig) const { return (v_orig + 0.5) * scale - 0.5 - crop_y; }
  // Back to the original image: the inverses of u() and v().
  double u_image(double u_model) const { return (u_model + 0.5 + crop_x) / scale - 0.5; }
  double v_image(double v_model) const { return (v_model + 0.5 + crop_y) / scale - 0.5; }
};

// How an image from `camera` maps to the model camera. Throws when the camera cannot fill the
// model image (too small a field of view at fx = 400).
ResizePlan plan_resize(const CameraModel& camera, const ModelCamera& model);

// nearest: each model pixel takes one source pixel's value (depth, where averaging would mix a
// foreground and a background surface into a depth neither has).
cv::Mat resize_image(const cv::Mat& image, const ResizePlan& plan, bool nearest = false);
CameraModel resize_camera(const CameraModel& camera, const ResizePlan& plan);
// A view's camera and keypoints (u, v) in the model camera (planned from the view's own camera).
View resize_view(const View& view, const ModelCamera& model);
FrameLabels resize_labels(const FrameLabels& labels, const ModelCamera& model);

}  // namespace kp::tod
