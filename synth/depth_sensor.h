// What a depth camera returns, from a rendered first-surface depth: the noise, holes and flying
// pixels a structured-light or time-of-flight sensor gives, applied to the renderer's depth of
// the scene (for glass the renderer's `tof` kind already sees through it: the optical path along
// the refracted light to what lies behind, nothing at grazing angles). The model and its defaults:
//   - range: nothing returned nearer than min_range or farther than max_range;
//   - edges: where the depth within a 3x3 neighbourhood spans more than edge_jump, a pixel returns
//     nothing with probability edge_hole, else a "flying pixel" between the near and far surface
//     (uniformly mixed), as sensors that average over a footprint do. Where the depth reads through
//     a surface (glass), that surface's own edges count too: a footprint on a glass's silhouette
//     mixes the glass with what lies beside it, as one on an opaque object's does;
//   - noise: Gaussian along the ray with sd noise_floor + noise_quadratic * z^2 (structured light's
//     error grows with the square of the distance: 1.9 mm at 0.6 m, 3.5 mm at 1 m with the defaults);
//   - dropout: each remaining pixel returns nothing with probability dropout (speckle).
// Deterministic in the seed.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>

namespace kp::synth {

struct DepthSensor {
  double min_range = 0.2, max_range = 4.0;  // m
  double edge_jump = 0.03;                  // m
  double edge_hole = 0.5;
  double noise_floor = 0.001;       // m
  double noise_quadratic = 0.0025;  // m per m^2
  double dropout = 0.01;
};

// depth: CV_32F metres, 0 where nothing was hit; returns the sensor's reading of it (CV_32F, 0 = none).
// surfaces (optional, the same size): the first surfaces' depth where `depth` reads through them
// (the glass rendered as if opaque), whose edges are edges too; empty: depth's own only.
cv::Mat sense_depth(const cv::Mat& depth, const DepthSensor& sensor, std::uint64_t seed, const cv::Mat& surfaces = {});

}  // namespace kp::synth
