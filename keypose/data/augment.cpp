#include "keypose/data/augment.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace kp::tod {

namespace {

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo == hi ? lo : std::uniform_real_distribution<double>(lo, hi)(rng);
}
bool coin(std::mt19937_64& rng) { return std::bernoulli_distribution(0.5)(rng); }

// A fixed table of standard normal values; a sample's noise is a window of it at a seeded offset.
// Far cheaper than drawing 2 x 65k normals per sample, and as good for augmentation.
const std::vector<float>& normal_table() {
  static const std::vector<float> table = [] {
    std::vector<float> t(std::size_t{1} << 21);
    std::mt19937_64 rng(0x5eed);
    std::normal_distribution<float> n;
    for (auto& v : t) v = n(rng);
    return t;
  }();
  return table;
}

cv::Mat to_cv(const Eigen::Matrix3d& m) {
  cv::Mat r(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.at<double>(i, j) = m(i, j);
  return r;
}

}  // namespace

ImageJitter draw_jitter(const AugmentConfig& c, std::mt19937_64& rng) {
  // The reference's do_composite: gamma ~ U(gamma), noise sd ~ U(0, noise) * 0.5 (its 0..255
  // "noise" scaled by 0.5 / 255 on [0, 1] images), blur sigma ~ U(blur); then inputs.py's
  // random_hue / _saturation / _contrast / _brightness.
  ImageJitter j;
  j.gamma = uniform(rng, c.gamma_min, c.gamma_max);
  j.noise = 0.5 * uniform(rng, 0, c.noise);
  j.blur = uniform(rng, c.blur_min, c.blur_max);
  j.hue = uniform(rng, -c.hue, c.hue);
  j.saturation = uniform(rng, c.saturation_min, c.saturation_max);
  j.contrast = uniform(rng, c.contrast_min, c.contrast_max);
  j.brightness = uniform(rng, -c.brightness, c.brightness);
  j.noise_seed = rng();
  return j;
}

Augmentation draw_augmentation(const AugmentConfig& c, const CropSpec& crop, std::mt19937_64& rng) {
  Augmentation a;
  // Draw every value whether or not it is used, so switching one augmentation off leaves the
  // others' draws unchanged.
  const bool mirror = coin(rng);
  const double rot = uniform(rng, -1, 1) * c.rot_x_deg * M_PI / 180.0;
  const double du = uniform(rng, -1, 1) * c.dither, dv = uniform(rng, -1, 1) * c.dither;
  // The reference's do_occlude: always one ellipse, centred on a random pixel of the crop, each
  // semi-axis ~ U(1, 2 sqrt(area / pi) occ_fraction), any orientation.
  const double reach = 2.0 * std::sqrt(crop.width * crop.height / M_PI) * c.occ_fraction;
  const double ax = uniform(rng, 1, std::max(1.0, reach)), ay = uniform(rng, 1, std::max(1.0, reach));
  const double angle = uniform(rng, -180, 180);
  const double ex = std::floor(uniform(rng, 0, crop.width)), ey = std::floor(uniform(rng, 0, crop.height));
  a.left = draw_jitter(c, rng);
  a.right = draw_jitter(c, rng);

  a.mirror = c.mirror && mirror;
  a.rot_x = rot;
  a.dither_u = du;
  a.dither_v = dv;
  if (c.occ_fraction > 0) {
    a.occlude = true;
    a.ellipse =
        cv::RotatedRect(cv::Point2f(static_cast<float>(ex), static_cast<float>(ey)),
                        cv::Size2f(static_cast<float>(2 * ax), static_cast<float>(2 * ay)), static_cast<float>(angle));
  }
  return a;
}

View mirror_view(const View& left, int width) {
  View m = left;
  const double w1 = width - 1;
  m.camera.cx = w1 - left.camera.cx;
  Eigen::Matrix4d flip = Eigen::Matrix4d::Identity();
  flip(0, 0) = -1;
  m.world_to_camera = flip * right_from_left(left.world_to_camera, left.camera.baseline);
  for (std::size_t i = 0; i < m.keypoints.size(); ++i) {
    const auto& k = left.keypoints[i];
    m.keypoints[i].u = mirror_uvd({k.u, k.v, left.camera.disparity(k.z)}, width).x();
  }
  return m;
}

Eigen::Vector3d mirror_uvd(const Eigen::Vector3d& uvd, int width) {
  return {width - 1 - (uvd.x() - uvd.z()), uvd.y(), uvd.z()};
}

Eigen::Matrix3d rotate_view(View& view, double angle) {
  const Eigen::Matrix3d r = rotation_x(angle);
  const Eigen::Matrix3d k = view.camera.K();
  // New camera frame X' = R^T X: the camera turned by R.
  for (std::size_t i = 0; i < view.keypoints.size(); ++i) {
    const Eigen::Vector3d x = r.transpose() * view.camera_point(i);
    const Eigen::Vector3d uvd = view.camera.xyz_to_uvd(x);
    view.keypoints[i].u = uvd.x();
    view.keypoints[i].v = uvd.y();
    view.keypoints[i].z = x.z();
  }
  Eigen::Matrix4d rt = Eigen::Matrix4d::Identity();
  rt.topLeftCorner<3, 3>() = r.transpose();
  view.world_to_camera = rt * view.world_to_camera;
  return k * r.transpose() * k.inverse();
}

GeometricWarp augment_geometry(View& left, bool mirror, double rot_x, int width) {
  GeometricWarp g;
  if (mirror) {
    left = mirror_view(left, width);
    Eigen::Matrix3d f;
    f << -1, 0, width - 1, 0, 1, 0, 0, 0, 1;
    g.left_from = f;   // applied to the right source image
    g.right_from = f;  // applied to the left source image
    g.swapped = true;
  }
  if (rot_x != 0) {
    const Eigen::Matrix3d h = rotate_view(left, rot_x);
    const Eigen::Matrix3d back = h.inverse();
    g.left_from = g.left_from * back;
    g.right_from = g.right_from * back;
  }
  return g;
}

cv::Mat warp_crop(const cv::Mat& source, const Eigen::Matrix3d& from, int x0, int y0, int width, int height) {
  Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
  shift(0, 2) = x0;
  shift(1, 2) = y0;
  const Eigen::Matrix3d map = from * shift;  // crop pixel -> source pixel
  cv::Mat out;
  const bool translation =
      (map - Eigen::Matrix3d::Identity()).topLeftCorner<3, 2>().norm() < 1e-12 && map.row(2).norm() == 1.0;
  const double tx = map(0, 2), ty = map(1, 2);
  if (translation && tx == std::round(tx) && ty == std::round(ty) && tx >= 0 && ty >= 0 && tx + width <= source.cols &&
      ty + height <= source.rows) {
    source(cv::Rect(static_cast<int>(tx), static_cast<int>(ty), width, height)).copyTo(out);
    return out;
  }
  cv::warpPerspective(source, out, to_cv(map), cv::Size(width, height), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                      cv::BORDER_REPLICATE);
  return out;
}

namespace {

// Adds N(0, sd) noise (0..1 units) from the normal table at a seeded offset, or drawn when the
// image is larger than the table.
void add_noise(cv::Mat& f, double sd, std::uint64_t seed) {
  if (sd <= 0) return;
  const auto& table = normal_table();
  const std::size_t count = f.total() * 3;
  if (count <= table.size()) {
    const std::size_t start = ((seed * 0x9e3779b97f4a7c15ull) >> 11) % (table.size() - count + 1);
    const cv::Mat n(f.rows, f.cols, CV_32FC3, const_cast<float*>(table.data() + start));
    cv::scaleAdd(n, sd, f, f);
  } else {
    cv::Mat n(f.size(), CV_32FC3);
    cv::RNG(seed).fill(n, cv::RNG::NORMAL, 0.0, sd);
    f += n;
  }
}

void clip01(cv::Mat& f) {
  cv::max(f, 0.0, f);
  cv::min(f, 1.0, f);
}

}  // namespace

void jitter_image(cv::Mat& image, const ImageJitter& j, const cv::Mat& occluder) {
  cv::Mat f;
  image.convertTo(f, CV_32FC3, 1.0 / 255);
  if (j.gamma != 1) cv::pow(f, j.gamma, f);
  add_noise(f, j.noise / 255, j.noise_seed);
  clip01(f);
  if (!occluder.empty()) f.setTo(cv::Scalar::all(0.5), occluder);
  if (j.blur > 0) cv::GaussianBlur(f, f, cv::Size(0, 0), j.blur);
  add_noise(f, j.noise / 255, j.noise_seed ^ 0x5bd1e995u);
  clip01(f);
  if (j.hue != 0 || j.saturation != 1) {
    cv::Mat hsv;
    cv::cvtColor(f, hsv, cv::COLOR_BGR2HSV);  // float: H in [0, 360), S and V in [0, 1]
    const float shift = static_cast<float>(j.hue * 360), sat = static_cast<float>(j.saturation);
    for (int y = 0; y < hsv.rows; ++y)
      for (auto *p = hsv.ptr<cv::Vec3f>(y), *e = p + hsv.cols; p != e; ++p) {
        float h = (*p)[0] + shift;
        (*p)[0] = h - 360.0f * std::floor(h / 360.0f);
        (*p)[1] = std::clamp((*p)[1] * sat, 0.0f, 1.0f);
      }
    cv::cvtColor(hsv, f, cv::COLOR_HSV2BGR);
  }
  if (j.contrast != 1) {  // tf.image.adjust_contrast: about each channel's mean
    const cv::Scalar mean = cv::mean(f);
    f = (f - mean) * j.contrast + mean;
  }
  if (j.brightness != 0) f += cv::Scalar::all(j.brightness / 255);
  f.convertTo(image, CV_8UC3, 255.0);  // saturating: the final clip to [0, 1]
}

cv::Mat occluder_mask(const Augmentation& a, cv::Size size) {
  cv::Mat occluder;
  if (a.occlude) {
    occluder = cv::Mat::zeros(size, CV_8UC1);
    cv::ellipse(occluder, a.ellipse, cv::Scalar(255), cv::FILLED, cv::LINE_8);
  }
  return occluder;
}

void photometric(cv::Mat& left, cv::Mat& right, const Augmentation& a) {
  const cv::Mat occluder = occluder_mask(a, left.size());
  jitter_image(left, a.left, occluder);
  jitter_image(right, a.right, occluder);
}

}  // namespace kp::tod
