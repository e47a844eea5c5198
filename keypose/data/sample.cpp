#include "keypose/data/sample.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "keypose/data/image_io.h"

namespace kp::tod {

namespace {

std::vector<View> first_proj(const std::vector<View>& proj) {
  return {proj.begin(), proj.begin() + std::min<std::ptrdiff_t>(kProjViews, static_cast<std::ptrdiff_t>(proj.size()))};
}

// The frame's mask as the left crop sees it (0..1, zero under the occluder). Mirrored, the left
// crop is the right image's, whose mask the dataset does not have: the left mask moved by the
// keypoints' mean disparity stands in for it (off by the object's spread in disparity, a pixel
// or two at the corpus's depths: what a target for finding, not for segmenting, can bear).
cv::Mat mask_crop(const ModelFrame& frame, const GeometricWarp& g, const CropWindow& crop, const Augmentation& a) {
  Eigen::Matrix3d from = g.left_from;
  if (g.swapped) {
    double d = 0;
    for (const Keypoint& k : frame.left_view.keypoints) d += frame.left_view.camera.disparity(k.z);
    Eigen::Matrix3d right_to_left = Eigen::Matrix3d::Identity();
    right_to_left(0, 2) =
        frame.left_view.keypoints.empty() ? 0 : d / static_cast<double>(frame.left_view.keypoints.size());
    from = right_to_left * from;
  }
  cv::Mat out;
  warp_crop(frame.mask, from, crop.left_x, crop.top, crop.width, crop.height).convertTo(out, CV_32F, 1.0 / 255);
  if (const cv::Mat occluder = occluder_mask(a, out.size()); !occluder.empty()) out.setTo(0, occluder);
  return out;
}

// The frame's depth points in the sample's left crop (tod::crop_depth_points); false when none.
bool crop_points(const ModelFrame& f, Sample& s, const cv::Mat& occluder, int count, std::mt19937_64& rng) {
  const Eigen::Matrix4d to_sample = s.left_view.world_to_camera * invert_transform(f.left_view.world_to_camera);
  CropPoints p =
      crop_depth_points(f.depth, f.left_view.camera, to_sample, s.left_view.camera, s.crop, occluder, count, rng);
  if (p.points.empty()) return false;
  s.points = std::move(p.points);
  s.point_pixels = std::move(p.pixels);
  return true;
}

constexpr const char* kNoDepth = ": no depth in the crop (the sensor returned nothing there)";

}  // namespace

CropPoints crop_depth_points(const cv::Mat& depth, const CameraModel& camera, const Eigen::Matrix4d& to_view,
                             const CameraModel& view, const CropWindow& crop, const cv::Mat& occluder, int count,
                             std::mt19937_64& rng) {
  std::vector<std::pair<Eigen::Vector3f, int>> inside;
  for (int y = 0; y < depth.rows; ++y) {
    const float* row = depth.ptr<float>(y);
    for (int x = 0; x < depth.cols; ++x) {
      const double z = row[x];
      if (!(z > 0)) continue;
      const Eigen::Vector4d p((x - camera.cx) * z / camera.fx, (y - camera.cy) * z / camera.fy, z, 1);
      const Eigen::Vector3d q = (to_view * p).head<3>();
      if (q.z() <= 0) continue;
      const double fu = view.fx * q.x() / q.z() + view.cx - crop.left_x,
                   fv = view.fy * q.y() / q.z() + view.cy - crop.top;
      if (!(fu > -1 && fu < crop.width + 1 && fv > -1 && fv < crop.height + 1)) continue;  // (NaN too) before rounding
      const long u = std::lround(fu), v = std::lround(fv);
      if (u < 0 || v < 0 || u >= crop.width || v >= crop.height) continue;
      if (!occluder.empty() && occluder.at<uchar>(static_cast<int>(v), static_cast<int>(u))) continue;
      inside.emplace_back(q.cast<float>(), static_cast<int>(v * crop.width + u));
    }
  }
  CropPoints out;
  if (inside.empty()) return out;
  std::shuffle(inside.begin(), inside.end(), rng);
  for (std::size_t i = 0; i < static_cast<std::size_t>(count); ++i) {
    out.points.push_back(inside[i % inside.size()].first);
    out.pixels.push_back(inside[i % inside.size()].second);
  }
  return out;
}

void require_depth(const Sequence& seq, const Frame& frame, DepthSource source) {
  const std::filesystem::path p = depth_path(seq.dir, frame.id, source);
  KP_REQUIRE(std::filesystem::is_regular_file(p), p.string(),
             ": missing; a network that reads depth (depth: ", depth_source_name(source),
             ") needs it for every frame (keypose synth corpus --registered-depth "
             "renders it for a synthetic corpus)");
}

void require_mask(const Sequence& seq, const Frame& frame) {
  KP_REQUIRE(!frame.mask.empty(), seq.dir.string(), ": frame ", frame.id, " has no mask (", frame.id,
             "_mask.png), which the finder's mask target (find_target: mask) trains towards");
}

CropSpec crop_spec(const ModelConfig& m) { return {m.crop_width, m.crop_height, m.crop_offset, 10}; }

ModelFrame load_model_frame(const Sequence& seq, const Frame& frame, const ModelCamera& model,
                            const FrameParts& parts) {
  const StereoImages im = load_images(seq, frame);
  ModelFrame f;
  f.source = seq.object + "/" + seq.name + "/" + frame.id;
  const ResizePlan plan = plan_resize(frame.left.kp_target.camera, model);
  f.left = resize_image(im.left, plan);
  f.right = resize_image(im.right, plan);
  const FrameLabels labels = resize_labels(frame.left, model);
  f.left_view = labels.kp_target;
  f.proj = labels.proj_targets;
  f.mirrored = labels.mirrored;
  if (parts.depth) {
    require_depth(seq, frame, *parts.depth);
    f.depth =
        resize_image(read_depth(depth_path(seq.dir, frame.id, *parts.depth), im.left.cols, im.left.rows), plan, true);
  }
  if (parts.mask) {
    require_mask(seq, frame);
    cv::Mat mask = read_image(frame.mask, ImageMode::gray, "the object's mask");
    KP_REQUIRE(mask.size() == im.left.size(), frame.mask.string(), ": the mask is ", mask.cols, "x", mask.rows,
               ", the left image ", im.left.cols, "x", im.left.rows);
    cv::compare(mask, 0, mask, cv::CMP_GT);  // any non-zero value is the object (0/255 or an object id)
    f.mask = resize_image(mask, plan);
  }
  if (const auto twin = load_object_free_images(seq, frame)) {
    f.free_left = resize_image(twin->left, plan);
    f.free_right = resize_image(twin->right, plan);
  }
  return f;
}

std::optional<CropWindow> crop_away_from(const View& view, const CropSpec& spec, int width, int height,
                                         std::mt19937_64& rng) {
  const CentreRange r = crop_centre_range(spec, width, height, spec.margin);
  if (r.u_min > r.u_max || r.v_min > r.v_max) return std::nullopt;
  constexpr int kClear = 4;  // px between the crop's edge and the nearest keypoint
  for (int attempt = 0; attempt < 32; ++attempt) {
    const CropWindow w = crop_window(std::uniform_real_distribution<double>(r.u_min, r.u_max)(rng),
                                     std::uniform_real_distribution<double>(r.v_min, r.v_max)(rng), spec);
    bool clear = true;
    for (const Keypoint& k : view.keypoints)
      clear = clear && (k.u < w.left_x - kClear || k.u > w.left_x + w.width + kClear || k.v < w.top - kClear ||
                        k.v > w.top + w.height + kClear);
    if (clear) return w;
  }
  return std::nullopt;  // the object fills the image: an ordinary crop instead
}

SampleResult make_training_sample(const ModelFrame& frame, const AugmentConfig& cfg, const CropSpec& spec,
                                  std::uint64_t seed, int points) {
  std::mt19937_64 rng(seed);
  const Augmentation a = draw_augmentation(cfg, spec, rng);
  Sample s;
  s.source = frame.source;
  s.left_view = frame.left_view;
  s.proj = first_proj(frame.proj);
  s.mirrored = frame.mirrored != a.mirror;
  const GeometricWarp g = augment_geometry(s.left_view, a.mirror, a.rot_x, frame.left.cols);
  const Eigen::Vector2d c = s.left_view.centroid();
  s.crop = crop_window(c.x() + a.dither_u, c.y() + a.dither_v, spec);
  // Drawn only when asked for, so that configs without negative crops draw as they always have.
  if (cfg.negative_crops > 0 && std::uniform_real_distribution<double>(0, 1)(rng) < cfg.negative_crops) {
    // The twin at the object's place, so that the place alone cannot score (a finder trained on
    // crops away from the object only learnt where objects stand); away crops teach the rest.
    constexpr double kTwinShare = 0.5;
    if (!frame.free_left.empty() && std::uniform_real_distribution<double>(0, 1)(rng) < kTwinShare) {
      s.negative = s.twin = true;
    } else if (auto away = crop_away_from(s.left_view, spec, frame.left.cols, frame.left.rows, rng)) {
      s.crop = *away;
      s.negative = true;
    }
  }
  if (auto why = crop_problem(s.crop, frame.left.cols, frame.left.rows, spec.margin); !why.empty())
    return {std::nullopt, frame.source + ": " + why};
  const cv::Mat& left_img = s.twin ? frame.free_left : frame.left;
  const cv::Mat& right_img = s.twin ? frame.free_right : frame.right;
  const cv::Mat& left_src = g.swapped ? right_img : left_img;
  const cv::Mat& right_src = g.swapped ? left_img : right_img;
  s.left = warp_crop(left_src, g.left_from, s.crop.left_x, s.crop.top, s.crop.width, s.crop.height);
  s.right = warp_crop(right_src, g.right_from, s.crop.right_x, s.crop.top, s.crop.width, s.crop.height);
  photometric(s.left, s.right, a);
  if (!frame.mask.empty()) s.mask = s.twin ? cv::Mat::zeros(s.left.size(), CV_32F) : mask_crop(frame, g, s.crop, a);
  // Drawn last, and only with depth, so that the other draws stay what they were.
  if (points > 0 && !frame.depth.empty() && !crop_points(frame, s, occluder_mask(a, s.left.size()), points, rng))
    return {std::nullopt, frame.source + kNoDepth};
  s.targets = make_targets(s.left_view, s.proj, s.crop);
  if (s.negative) {
    std::fill(s.targets.visible.begin(), s.targets.visible.end(), 0.0f);
    for (auto& v : s.targets.proj_visible) std::fill(v.begin(), v.end(), 0.0f);
  }
  return {std::move(s), {}};
}

SampleResult make_eval_sample(const ModelFrame& frame, const CropSpec& spec, bool mirror, int points) {
  Sample s;
  s.source = frame.source;
  s.left_view = frame.left_view;
  s.proj = first_proj(frame.proj);
  s.mirrored = frame.mirrored != mirror;
  const GeometricWarp g = augment_geometry(s.left_view, mirror, 0, frame.left.cols);
  const Eigen::Vector2d c = s.left_view.centroid();
  s.crop = crop_window(c.x(), c.y(), spec);
  if (auto why = crop_problem(s.crop, frame.left.cols, frame.left.rows, spec.margin); !why.empty())
    return {std::nullopt, frame.source + (mirror ? " (mirrored): " : ": ") + why};
  if (mirror) {
    s.left = warp_crop(frame.right, g.left_from, s.crop.left_x, s.crop.top, s.crop.width, s.crop.height);
    s.right = warp_crop(frame.left, g.right_from, s.crop.right_x, s.crop.top, s.crop.width, s.crop.height);
  } else {
    extract_crops(frame.left, frame.right, s.crop, s.left, s.right);
  }
  if (points > 0 && !frame.depth.empty()) {
    std::mt19937_64 rng(kEvalPointSeed);
    if (!crop_points(frame, s, {}, points, rng))
      return {std::nullopt, frame.source + (mirror ? " (mirrored)" : "") + kNoDepth};
  }
  s.targets = make_targets(s.left_view, s.proj, s.crop);
  return {std::move(s), {}};
}

}  // namespace kp::tod
