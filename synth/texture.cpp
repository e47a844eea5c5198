#include "synth/texture.h"

#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "core/error.h"
#include "keypose/data/image_io.h"

namespace kp::synth {

namespace {

// Fractal value noise in [0, 1]: random grids of growing resolution, smoothly upsampled, summed.
cv::Mat fbm(int w, int h, double base_cells, int octaves, cv::RNG& rng) {
  cv::Mat acc = cv::Mat::zeros(h, w, CV_32F);
  double amp = 1, total = 0, cells = base_cells;
  for (int o = 0; o < octaves; ++o) {
    const int gw = std::max(2, static_cast<int>(cells * w / std::max(w, h))),
              gh = std::max(2, static_cast<int>(cells * h / std::max(w, h)));
    cv::Mat g(gh, gw, CV_32F), up;
    rng.fill(g, cv::RNG::UNIFORM, 0.0, 1.0);
    cv::resize(g, up, cv::Size(w, h), 0, 0, cv::INTER_CUBIC);
    acc += amp * up;
    total += amp;
    amp *= 0.5;
    cells *= 2;
  }
  acc /= total;
  cv::normalize(acc, acc, 0, 1, cv::NORM_MINMAX);
  return acc;
}

// Maps a [0, 1] field through a two-colour ramp (BGR).
cv::Mat ramp(const cv::Mat& f, cv::Vec3f a, cv::Vec3f b) {
  cv::Mat out(f.size(), CV_8UC3);
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) {
      const float t = std::clamp(f.at<float>(y, x), 0.0f, 1.0f);
      const cv::Vec3f c = a * (1 - t) + b * t;
      out.at<cv::Vec3b>(y, x) =
          cv::Vec3b(cv::saturate_cast<uchar>(c[0]), cv::saturate_cast<uchar>(c[1]), cv::saturate_cast<uchar>(c[2]));
    }
  return out;
}

cv::Mat pebbles(int w, int h, cv::RNG& rng) {
  // Worley cells: each pixel takes its nearest seed's colour, darkened towards cell borders.
  const int n = std::max(8, static_cast<int>(w * h / rng.uniform(400.0, 1600.0)));
  std::vector<cv::Point2f> seeds(static_cast<std::size_t>(n));
  std::vector<cv::Vec3f> colours(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    seeds[static_cast<std::size_t>(i)] = {rng.uniform(0.0f, static_cast<float>(w)),
                                          rng.uniform(0.0f, static_cast<float>(h))};
    const float g = rng.uniform(60.0f, 200.0f);
    colours[static_cast<std::size_t>(i)] = {g * rng.uniform(0.8f, 1.0f), g * rng.uniform(0.85f, 1.0f),
                                            g * rng.uniform(0.9f, 1.1f)};
  }
  const int cell = 48;  // bucket the seeds for a fast nearest search
  const int cw = w / cell + 1, ch = h / cell + 1;
  std::vector<std::vector<int>> buckets(static_cast<std::size_t>(cw * ch));
  for (int i = 0; i < n; ++i)
    buckets[static_cast<std::size_t>(static_cast<int>(seeds[static_cast<std::size_t>(i)].y) / cell * cw +
                                     static_cast<int>(seeds[static_cast<std::size_t>(i)].x) / cell)]
        .push_back(i);
  cv::Mat grain = fbm(w, h, 64, 3, rng);
  cv::Mat out(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      float d1 = 1e30f, d2 = 1e30f;
      int best = 0;
      const int bx = x / cell, by = y / cell;
      for (int yy = std::max(0, by - 2); yy <= std::min(ch - 1, by + 2); ++yy)
        for (int xx = std::max(0, bx - 2); xx <= std::min(cw - 1, bx + 2); ++xx)
          for (int i : buckets[static_cast<std::size_t>(yy * cw + xx)]) {
            const cv::Point2f d =
                seeds[static_cast<std::size_t>(i)] - cv::Point2f(static_cast<float>(x), static_cast<float>(y));
            const float dd = d.dot(d);
            if (dd < d1) {
              d2 = d1;
              d1 = dd;
              best = i;
            } else if (dd < d2) {
              d2 = dd;
            }
          }
      const float edge = std::clamp((std::sqrt(d2) - std::sqrt(d1)) / 4.0f, 0.0f, 1.0f);
      const cv::Vec3f c =
          colours[static_cast<std::size_t>(best)] * (0.35f + 0.65f * edge) * (0.85f + 0.3f * grain.at<float>(y, x));
      out.at<cv::Vec3b>(y, x) =
          cv::Vec3b(cv::saturate_cast<uchar>(c[0]), cv::saturate_cast<uchar>(c[1]), cv::saturate_cast<uchar>(c[2]));
    }
  return out;
}

cv::Mat wood(int w, int h, cv::RNG& rng) {
  // Growth rings bent by low-frequency turbulence, and fine grain: noise stretched along x.
  cv::Mat turb = fbm(w, h, 5, 3, rng), grain_small(h, std::max(2, w / 60), CV_32F), grain;
  rng.fill(grain_small, cv::RNG::UNIFORM, 0.0, 1.0);
  cv::resize(grain_small, grain, cv::Size(w, h), 0, 0, cv::INTER_LINEAR);
  cv::Mat f(h, w, CV_32F);
  const double cy = rng.uniform(-0.5, 1.5) * h, period = rng.uniform(14.0, 24.0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double r = std::abs(y - cy) + 0.015 * x + 60 * turb.at<float>(y, x);
      const double ring = 0.5 + 0.5 * std::sin(2 * M_PI * r / period);
      f.at<float>(y, x) = static_cast<float>(0.55 * std::pow(ring, 4) + 0.45 * grain.at<float>(y, x));
    }
  // Ramp colours vary around oak: every seed a different stain.
  const float tone = rng.uniform(0.6f, 1.25f);
  const cv::Vec3f dark(50 * tone * rng.uniform(0.7f, 1.3f), 95 * tone, 150 * tone * rng.uniform(0.85f, 1.1f));
  const cv::Vec3f light(105 * tone * rng.uniform(0.8f, 1.2f), 160 * tone, std::min(250.0f, 205 * tone));
  return ramp(f, dark, light);
}

cv::Mat stripes(int w, int h, cv::RNG& rng) {
  // Bands of 2-4 colours at a random angle and period, softly wavy.
  const int n = rng.uniform(2, 5);
  std::vector<cv::Vec3f> colours;
  for (int i = 0; i < n; ++i)
    colours.emplace_back(rng.uniform(20.0f, 235.0f), rng.uniform(20.0f, 235.0f), rng.uniform(20.0f, 235.0f));
  const double ang = rng.uniform(0.0, M_PI), period = rng.uniform(10.0, 40.0), wave = rng.uniform(0.0, 8.0);
  const cv::Mat turb = fbm(w, h, 4, 2, rng);
  cv::Mat out(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double t = (x * std::cos(ang) + y * std::sin(ang) + wave * 6 * turb.at<float>(y, x)) / period;
      const int band = static_cast<int>(std::floor(t)) % n;
      const cv::Vec3f c = colours[static_cast<std::size_t>(band < 0 ? band + n : band)];
      out.at<cv::Vec3b>(y, x) =
          cv::Vec3b(cv::saturate_cast<uchar>(c[0]), cv::saturate_cast<uchar>(c[1]), cv::saturate_cast<uchar>(c[2]));
    }
  return out;
}

cv::Mat blobs(int w, int h, cv::RNG& rng) {
  // Camouflage: three fractal fields, each thresholded into patches of its own colour.
  cv::Mat out(h, w, CV_8UC3, cv::Scalar(rng.uniform(30, 220), rng.uniform(30, 220), rng.uniform(30, 220)));
  for (int layer = 0; layer < 3; ++layer) {
    const cv::Mat f = fbm(w, h, rng.uniform(3.0, 12.0), 3, rng);
    const float cut = rng.uniform(0.45f, 0.7f);
    const cv::Vec3b c(rng.uniform(20, 235), rng.uniform(20, 235), rng.uniform(20, 235));
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        if (f.at<float>(y, x) > cut) out.at<cv::Vec3b>(y, x) = c;
  }
  return out;
}

cv::Mat fabric(int w, int h, cv::RNG& rng) {
  cv::Mat n = fbm(w, h, 30, 3, rng);
  const double period = rng.uniform(5.0, 8.0);
  const cv::Vec3f warp(rng.uniform(40.0f, 160.0f), rng.uniform(40.0f, 160.0f), rng.uniform(40.0f, 160.0f));
  const cv::Vec3f weft = warp * 0.6f + cv::Vec3f(80, 80, 80);
  cv::Mat out(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double a = std::sin(2 * M_PI * x / period), b = std::sin(2 * M_PI * y / period);
      const bool over = (static_cast<int>(x / period) + static_cast<int>(y / period)) % 2 == 0;
      const cv::Vec3f base = over ? warp : weft;
      const float shade = static_cast<float>(0.7 + 0.2 * (over ? std::abs(b) : std::abs(a)) + 0.2 * n.at<float>(y, x));
      const cv::Vec3f c = base * shade;
      out.at<cv::Vec3b>(y, x) =
          cv::Vec3b(cv::saturate_cast<uchar>(c[0]), cv::saturate_cast<uchar>(c[1]), cv::saturate_cast<uchar>(c[2]));
    }
  return out;
}

cv::Mat checker(int w, int h, cv::RNG& rng) {
  const int sq = std::max(4, static_cast<int>(rng.uniform(16, 28)));
  cv::Mat out(h, w, CV_8UC3);
  const cv::Vec3b a(rng.uniform(20, 80), rng.uniform(20, 80), rng.uniform(20, 80));
  const cv::Vec3b b(rng.uniform(170, 240), rng.uniform(170, 240), rng.uniform(170, 240));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) out.at<cv::Vec3b>(y, x) = ((x / sq + y / sq) % 2) ? a : b;
  return out;
}

}  // namespace

const std::vector<std::string>& texture_names() {
  static const std::vector<std::string> names{"pebbles", "wood", "fabric", "noise", "checker", "stripes", "blobs"};
  return names;
}

namespace {

// The pattern of a family (or an image file), before its tone.
cv::Mat make_pattern(const std::string& name, int w, int h, std::uint64_t seed) {
  cv::RNG rng(seed * 0x9e3779b97f4a7c15ull + 17);
  if (name == "pebbles") return pebbles(w, h, rng);
  if (name == "wood") return wood(w, h, rng);
  if (name == "fabric") return fabric(w, h, rng);
  if (name == "checker") return checker(w, h, rng);
  if (name == "stripes") return stripes(w, h, rng);
  if (name == "blobs") return blobs(w, h, rng);
  if (name == "noise") {
    cv::Mat f = fbm(w, h, 24, 5, rng);
    return ramp(f, {rng.uniform(10.0f, 60.0f), rng.uniform(10.0f, 60.0f), rng.uniform(10.0f, 60.0f)},
                {rng.uniform(150.0f, 250.0f), rng.uniform(150.0f, 250.0f), rng.uniform(150.0f, 250.0f)});
  }
  if (std::filesystem::is_regular_file(name)) {
    cv::Mat img = read_image(name, ImageMode::color, "the texture image");
    cv::Mat out;
    cv::resize(img, out, cv::Size(w, h), 0, 0, cv::INTER_AREA);
    return out;
  }
  std::string known;
  for (const auto& n : texture_names()) known += (known.empty() ? "" : ", ") + n;
  throw Error(detail::concat("unknown texture '", name, "': use one of ", known, ", or the path of an image file"));
}

}  // namespace

cv::Mat make_texture(const std::string& name, int w, int h, std::uint64_t seed, const MatTone& tone) {
  KP_REQUIRE(w > 0 && h > 0, "texture: size ", w, "x", h, " must be positive");
  KP_REQUIRE(tone.contrast >= 0 && tone.contrast <= 1, "texture: contrast ", tone.contrast, " must be 0..1");
  for (int c = 0; c < 3; ++c)
    KP_REQUIRE(tone.level[c] >= 0 && tone.level[c] <= 255, "texture: level ", tone.level[c], " must be 0..255");
  cv::Mat t = make_pattern(name, w, h, seed);
  if (tone.contrast == 1) return t;
  cv::Mat f;
  t.convertTo(f, CV_32FC3, tone.contrast);
  f += cv::Scalar(tone.level[0], tone.level[1], tone.level[2]) * (1 - tone.contrast);
  f.convertTo(t, CV_8UC3);
  return t;
}

}  // namespace kp::synth
