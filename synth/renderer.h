// A ray tracer for the synthetic scene: the board/table plane with soft shadows, the room, and
// the object either as glass (refraction with index `ior`, Schlick-Fresnel reflection, Beer
// absorption, a highlight from the light) or as its opaque diffuse twin. One ray per pixel, then
// a slight lens blur; everything per pixel is deterministic.
#pragma once

#include <opencv2/core.hpp>

#include "keypose/data/geometry.h"
#include "synth/scene.h"

namespace kp::synth {

struct View {
  tod::CameraModel camera;  // intrinsics (baseline unused)
  Eigen::Matrix4d world_to_camera = Eigen::Matrix4d::Identity();
};

enum class DepthKind {
  none,
  truth,  // z of the first surface, the object opaque
  tof,    // a time-of-flight camera: on glass the optical path along the refracted light to what lies behind
};

struct RenderResult {
  cv::Mat image;  // CV_8UC3 BGR (empty when only depth is asked for)
  cv::Mat mask;   // CV_8UC1, 255 where the primary ray meets the object
  cv::Mat depth;  // CV_32F metres (camera z), 0 invalid; only with a depth kind
};

struct RenderOptions {
  bool image = true;
  DepthKind depth = DepthKind::none;
  double lens_blur = 0.6;  // Gaussian sigma in px after tracing
};

RenderResult render(const Scene& scene, const View& view, const RenderOptions& options = {});

}  // namespace kp::synth
