#include "keypose/data/batch.h"

#include <algorithm>

#include "core/error.h"

namespace kp::tod {

namespace {
void put(std::vector<float>& out, const Eigen::Matrix4d& m) {
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) out.push_back(static_cast<float>(m(i, j)));
}
}  // namespace

void write_input_planes(const cv::Mat& left, const cv::Mat& right, float* dst) {
  KP_REQUIRE(left.type() == CV_8UC3 && right.type() == CV_8UC3 && left.size() == right.size(),
             "input crops must be two 8-bit colour images of one size");
  const std::size_t plane = left.total();
  int image = 0;
  for (const cv::Mat* m : {&left, &right}) {
    for (int y = 0; y < m->rows; ++y) {
      const auto* row = m->ptr<cv::Vec3b>(y);
      for (int x = 0; x < m->cols; ++x) {
        const std::size_t at = static_cast<std::size_t>(y) * m->cols + x;
        for (int c = 0; c < 3; ++c)  // BGR in, RGB planes out
          dst[(image * 3 + c) * plane + at] = (row[x][2 - c] / 255.0f - kImageMean[c]) / kImageStd[c];
      }
    }
    ++image;
  }
}

HostBatch assemble_batch(const std::vector<Sample>& samples) {
  KP_REQUIRE(!samples.empty(), "assemble_batch: no samples");
  HostBatch b;
  b.size = static_cast<int>(samples.size());
  b.num_kp = static_cast<int>(samples[0].targets.uvd.size());
  b.height = samples[0].left.rows;
  b.width = samples[0].left.cols;
  const std::size_t per_image = static_cast<std::size_t>(6) * b.height * b.width;
  b.images.resize(per_image * samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const Sample& s = samples[i];
    const auto& t = s.targets;
    KP_REQUIRE(static_cast<int>(t.uvd.size()) == b.num_kp && s.left.rows == b.height && s.left.cols == b.width,
               "assemble_batch: sample ", s.source, " differs in keypoints or crop size from ", samples[0].source);
    write_input_planes(s.left, s.right, b.images.data() + i * per_image);
    for (int k = 0; k < b.num_kp; ++k) {
      for (int c = 0; c < 3; ++c) b.uvd.push_back(static_cast<float>(t.uvd[static_cast<std::size_t>(k)][c]));
      b.visible.push_back(t.visible[static_cast<std::size_t>(k)]);
    }
    put(b.crop_to_camera, t.crop_to_camera);
    put(b.to_world, t.to_world);
    for (int v = 0; v < kProjViews; ++v) {
      put(b.proj, t.proj[v]);
      b.proj_valid.push_back(t.proj_valid[v] ? 1.0f : 0.0f);
      for (int k = 0; k < b.num_kp; ++k) {
        b.proj_uv.push_back(static_cast<float>(t.proj_uv[v][static_cast<std::size_t>(k)].x()));
        b.proj_uv.push_back(static_cast<float>(t.proj_uv[v][static_cast<std::size_t>(k)].y()));
        b.proj_visible.push_back(t.proj_visible[v][static_cast<std::size_t>(k)]);
      }
    }
    b.crop_origin.push_back(static_cast<float>(s.crop.left_x));
    b.crop_origin.push_back(static_cast<float>(s.crop.right_x));
    b.crop_origin.push_back(static_cast<float>(s.crop.top));
    b.sources.push_back(s.source);
    b.negative.push_back(s.negative ? 1.0f : 0.0f);
  }
  const bool masks = std::all_of(samples.begin(), samples.end(), [](const Sample& s) { return !s.mask.empty(); });
  if (masks)
    for (const Sample& s : samples) {
      KP_REQUIRE(s.mask.type() == CV_32F && s.mask.size() == s.left.size() && s.mask.isContinuous(),
                 "assemble_batch: sample ", s.source, "'s mask is not a float map of its crop's size");
      b.mask.insert(b.mask.end(), s.mask.ptr<float>(), s.mask.ptr<float>() + s.mask.total());
    }
  const bool points = std::all_of(samples.begin(), samples.end(), [&](const Sample& s) {
    return !s.points.empty() && s.points.size() == samples[0].points.size();
  });
  if (points) {
    b.num_points = static_cast<int>(samples[0].points.size());
    for (const Sample& s : samples) append_points(b, s.points, s.point_pixels);
  }
  return b;
}

void append_points(HostBatch& b, const std::vector<Eigen::Vector3f>& points, const std::vector<int>& pixels) {
  KP_REQUIRE(points.size() == pixels.size(), "append_points: ", points.size(), " points, ", pixels.size(), " pixels");
  for (const Eigen::Vector3f& p : points) b.points.insert(b.points.end(), {p.x(), p.y(), p.z()});
  b.point_pixels.insert(b.point_pixels.end(), pixels.begin(), pixels.end());
}

}  // namespace kp::tod
