#include "keypose/data/augment.h"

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

Augmentation draw_augmentation(const AugmentConfig& c, const CropSpec& crop, std::mt19937_64& rng) {
  Augmentation a;
  // Draw every value whether or not it is used, so switching one augmentation off leaves the
  // others' draws unchanged.
  const bool mirror = coin(rng);
  const double rot = uniform(rng, -1, 1) * c.rot_x_deg * M_PI / 180.0;
  const double du = uniform(rng, -1, 1) * c.dither, dv = uniform(rng, -1, 1) * c.dither;
  const bool occ = coin(rng);
  const double area = uniform(rng, 0.25, 1.0) * c.occ_fraction * crop.width * crop.height;
  const double aspect = uniform(rng, 0.5, 2.0), angle = uniform(rng, 0, 180);
  const double ex = uniform(rng, 0, crop.width), ey = uniform(rng, 0, crop.height);
  const double gamma = uniform(rng, c.gamma_min, c.gamma_max);
  const bool blur = coin(rng);
  const double sigma = uniform(rng, c.blur_min, c.blur_max);
  const double hue = uniform(rng, -c.hue, c.hue), sat = uniform(rng, c.saturation_min, c.saturation_max);
  const double con = uniform(rng, c.contrast_min, c.contrast_max), bri = uniform(rng, -c.brightness, c.brightness);
  a.noise_seed = rng();

  a.mirror = c.mirror && mirror;
  a.rot_x = rot;
  a.dither_u = du;
  a.dither_v = dv;
  if (c.occ_fraction > 0 && occ) {
    a.occlude = true;
    const double r = std::sqrt(area / M_PI);  // axes r*sqrt(aspect), r/sqrt(aspect) keep the area
    a.ellipse = cv::RotatedRect(cv::Point2f(static_cast<float>(ex), static_cast<float>(ey)),
                                cv::Size2f(static_cast<float>(2 * r * std::sqrt(aspect)), static_cast<float>(2 * r / std::sqrt(aspect))),
                                static_cast<float>(angle));
  }
  a.gamma = gamma;
  a.noise = c.noise;
  a.blur = (c.blur_max > 0 && blur) ? sigma : 0;
  a.hue = hue;
  a.saturation = sat;
  a.contrast = con;
  a.brightness = bri;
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
    const double u_right = k.u - left.camera.disparity(k.z);
    m.keypoints[i].u = w1 - u_right;
  }
  return m;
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
    g.left_from = f;  // applied to the right source image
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
  const bool translation = (map - Eigen::Matrix3d::Identity()).topLeftCorner<3, 2>().norm() < 1e-12 &&
                           map.row(2).norm() == 1.0;
  const double tx = map(0, 2), ty = map(1, 2);
  if (translation && tx == std::round(tx) && ty == std::round(ty) && tx >= 0 && ty >= 0 &&
      tx + width <= source.cols && ty + height <= source.rows) {
    source(cv::Rect(static_cast<int>(tx), static_cast<int>(ty), width, height)).copyTo(out);
    return out;
  }
  cv::warpPerspective(source, out, to_cv(map), cv::Size(width, height), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                      cv::BORDER_REPLICATE);
  return out;
}

void photometric(cv::Mat& left, cv::Mat& right, const Augmentation& a) {
  std::uint64_t noise_offset = a.noise_seed;
  for (cv::Mat* img : {&left, &right}) {
    cv::Mat& m = *img;
    if (a.hue != 0 || a.saturation != 1) {
      cv::Mat hsv;
      cv::cvtColor(m, hsv, cv::COLOR_BGR2HSV_FULL);
      const int shift = static_cast<int>(std::lround(a.hue * 256));
      for (int y = 0; y < hsv.rows; ++y)
        for (auto* p = hsv.ptr<cv::Vec3b>(y), *e = p + hsv.cols; p != e; ++p) {
          (*p)[0] = static_cast<uchar>(((*p)[0] + shift) & 255);
          (*p)[1] = cv::saturate_cast<uchar>((*p)[1] * a.saturation);
        }
      cv::cvtColor(hsv, m, cv::COLOR_HSV2BGR_FULL);
    }
    if (a.contrast != 1 || a.brightness != 0) {
      const double mean = cv::mean(m)[0] / 3 + cv::mean(m)[1] / 3 + cv::mean(m)[2] / 3;
      m.convertTo(m, -1, a.contrast, (1 - a.contrast) * mean + a.brightness);
    }
    if (a.gamma != 1) {
      cv::Mat lut(1, 256, CV_8U);
      for (int i = 0; i < 256; ++i) lut.at<uchar>(i) = cv::saturate_cast<uchar>(255.0 * std::pow(i / 255.0, a.gamma));
      cv::LUT(m, lut, m);
    }
    if (a.blur > 0) cv::GaussianBlur(m, m, cv::Size(0, 0), a.blur);
    if (a.noise > 0) {
      const auto& table = normal_table();
      const std::size_t count = m.total() * 3;
      if (count <= table.size()) {
        noise_offset = (noise_offset * 0x9e3779b97f4a7c15ull) >> 11;
        const std::size_t start = noise_offset % (table.size() - count + 1);
        const cv::Mat n(m.rows, m.cols, CV_32FC3, const_cast<float*>(table.data() + start));
        cv::Mat f;
        m.convertTo(f, CV_32FC3);
        cv::scaleAdd(n, a.noise, f, f);
        f.convertTo(m, CV_8UC3);
      } else {  // crops larger than the table: draw the noise
        cv::Mat n(m.size(), CV_32FC3), f;
        cv::RNG(noise_offset++).fill(n, cv::RNG::NORMAL, 0.0, a.noise);
        m.convertTo(f, CV_32FC3);
        f += n;
        f.convertTo(m, CV_8UC3);
      }
    }
    if (a.occlude) cv::ellipse(m, a.ellipse, cv::Scalar(128, 128, 128), cv::FILLED, cv::LINE_8);
  }
}

}  // namespace kp::tod
