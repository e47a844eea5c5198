// The keypoints (and, with a CAD keypoint file, the 6D pose) of one object in a rectified stereo
// pair, through the installed library's predictor API:
//   predict_pair MODEL LEFT RIGHT CAMERA U V [CAD]
// MODEL is a folder of `keypose train`, CAMERA the pair's data_params.pbtxt, (U, V) the object's
// centre in the left image. One line per keypoint: k u v disparity (px) x y z (m) [spread (px)].
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <opencv2/imgcodecs.hpp>

#include "core/version.h"
#include "keypose/predictor.h"

int main(int argc, char** argv) {
  if (argc != 7 && argc != 8) {
    std::fprintf(stderr, "usage: %s MODEL LEFT RIGHT CAMERA U V [CAD]\n", argv[0]);
    return 2;
  }
  try {
    kp::Predictor predictor(argv[1], {.cad = argc == 8 ? argv[7] : ""});
    const cv::Mat left = cv::imread(argv[2], cv::IMREAD_COLOR), right = cv::imread(argv[3], cv::IMREAD_COLOR);
    if (left.empty() || right.empty()) {
      std::fprintf(stderr, "predict_pair: cannot read %s\n", left.empty() ? argv[2] : argv[3]);
      return 1;
    }
    const kp::PredictRequest request{
        left, right, kp::tod::read_data_params(argv[4]).camera, {std::atof(argv[5]), std::atof(argv[6])}};
    const kp::Prediction p = predictor.predict(request);
    std::printf("KeyPose %s on %s\n", kp::kVersion, predictor.device_name().c_str());
    for (std::size_t k = 0; k < p.keypoints.size(); ++k) {
      const auto& kp = p.keypoints[k];
      std::printf("%zu %.9g %.9g %.9g %.9g %.9g %.9g", k, kp.uvd_image.x(), kp.uvd_image.y(), kp.uvd_image.z(),
                  kp.xyz.x(), kp.xyz.y(), kp.xyz.z());
      if (kp.spread_px) std::printf(" %.9g", *kp.spread_px);
      std::printf("\n");
    }
    if (p.pose) {
      const auto& t = p.pose->object_to_camera;
      std::printf("pose translation %.9g %.9g %.9g\n", t(0, 3), t(1, 3), t(2, 3));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "predict_pair: %s\n", e.what());
    return 1;
  }
  return 0;
}
