// Training augmentation. Geometric parts change the labels with the pixels:
//  - mirroring swaps left and right and mirrors both about the vertical axis, so the mirrored
//    right image is a valid left image of a mirrored world: rows and disparities are kept, u
//    becomes (W-1) - u of the other image, cx likewise, and the camera gains a mirrored x axis;
//  - rotation by up to +-rot degrees about the camera x axis warps both images with the
//    homography K R^T K^-1 (cameras rotated by R about their x axes stay rectified) and moves
//    the left camera's keypoints and pose with it;
// and both fold into one warp per crop from the cached frame. Photometric parts change pixels
// only, in the reference's order (its utils.do_occlude, do_composite and the tf.image calls of
// inputs.py): one grey occluding ellipse at the same pixels of both crops, then per image, each
// with its own draws: gamma, noise, the occluder painted grey, blur, noise again, then hue,
// saturation, contrast (about each channel's mean), brightness, clipped to 0..255. All draws
// come from one seeded generator.
#pragma once

#include <Eigen/Dense>
#include <opencv2/core.hpp>
#include <random>

#include "keypose/data/config.h"
#include "keypose/data/crop.h"
#include "keypose/data/tod_io.h"

namespace kp::tod {

// What one image of the pair gets (the reference draws these separately for left and right).
struct ImageJitter {
  double gamma = 1;
  double noise = 0;  // sd in 0..255 units of each of the two noise passes (before and after blur)
  double blur = 0;   // Gaussian sigma, px
  double hue = 0, saturation = 1, contrast = 1, brightness = 0;
  std::uint64_t noise_seed = 0;
};

struct Augmentation {
  bool mirror = false;
  double rot_x = 0;  // radians
  double dither_u = 0, dither_v = 0;
  bool occlude = false;
  cv::RotatedRect ellipse;  // in crop pixels
  ImageJitter left, right;
};

Augmentation draw_augmentation(const AugmentConfig& cfg, const CropSpec& crop, std::mt19937_64& rng);

// Label side of the geometric augmentation of a stereo frame whose images are width px wide.
// Returns the maps from augmented to source image pixels: left crop pixels come from the source
// image `*_from` names (the right image when mirrored).
struct GeometricWarp {
  Eigen::Matrix3d left_from = Eigen::Matrix3d::Identity(), right_from = Eigen::Matrix3d::Identity();
  bool swapped = false;  // left output is drawn from the right source image
};
GeometricWarp augment_geometry(View& left, bool mirror, double rot_x, int width);

// Mirrors a view's labels: the left view becomes the mirrored right camera (see above).
View mirror_view(const View& left, int width);
// A left-image point (u, v, disparity) in the mirrored pair of width px images: u -> w - 1 -
// (u - d), the point's u in the right image, flipped; v and d stay. Its own inverse.
Eigen::Vector3d mirror_uvd(const Eigen::Vector3d& uvd, int width);
// Rotates a view's camera by `angle` about its x axis; returns the pixel homography new <- old.
Eigen::Matrix3d rotate_view(View& view, double angle);

// Renders a crop of `source` through `from` (augmented full-image pixel -> source pixel).
cv::Mat warp_crop(const cv::Mat& source, const Eigen::Matrix3d& from, int x0, int y0, int width, int height);

// Pixel-only augmentation of the two crops (8-bit BGR; computed in float, rounded once).
void photometric(cv::Mat& left, cv::Mat& right, const Augmentation& a);
// The occluder photometric paints over both crops (CV_8U of `size`, non-zero inside), empty when
// a.occlude is off: what hides the object from the finder's mask target too.
cv::Mat occluder_mask(const Augmentation& a, cv::Size size);
// One image's part of it; `occluder` (CV_8U, non-zero inside) or empty.
void jitter_image(cv::Mat& image, const ImageJitter& j, const cv::Mat& occluder);

}  // namespace kp::tod
