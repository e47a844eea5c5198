#include "synth/scan.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <random>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/geometry.h"
#include "core/parallel.h"
#include "core/spread_evenly.h"
#include "keypose/data/depth_io.h"
#include "keypose/data/image_io.h"
#include "keypose/data/tod_io.h"
#include "synth/depth_sensor.h"
#include "synth/renderer.h"
#include "synth/texture.h"

namespace kp::synth {

namespace fs = std::filesystem;

tod::CameraModel tod_camera() { return {675.61713, 675.61713, 632.1181, 338.28537, 0.120007, 1280, 720}; }

namespace {

// In the partial folder of a scan being written: one empty file per finished frame, and the key
// of the options it is rendered with. Both go before the folder is renamed into place.
constexpr const char* kDoneFolder = ".frames_done";
constexpr const char* kKeyFile = ".scan_key.json";

using V3 = Eigen::Vector3d;

struct Setup {
  Scene scene;
  std::vector<Eigen::Matrix4d> poses;  // left world-to-camera per frame
  std::vector<V3> keypoints;           // world
  std::vector<int> tags_seen;
};

std::vector<double> flat(const Eigen::Matrix4d& m) {
  std::vector<double> v;
  for (int i = 0; i < 16; ++i) v.push_back(m(i / 4, i % 4));
  return v;
}

bool in_image(const tod::CameraModel& c, const Eigen::Matrix4d& w2c, const V3& p, double margin,
              Eigen::Vector2d* uv = nullptr) {
  const V3 q = tod::apply(w2c, p);
  if (q.z() <= 0.01) return false;
  const Eigen::Vector2d at = project(c, q);
  const double u = at.x(), v = at.y();
  if (uv) *uv = at;
  return u >= margin && v >= margin && u <= c.resx - 1 - margin && v <= c.resy - 1 - margin;
}

// Tags a detector can read: all corners in the image, facing the camera, edges of 12 px or more.
int tags_visible(const Board& b, const tod::CameraModel& c, const Eigen::Matrix4d& w2c) {
  int n = 0;
  const V3 eye = tod::apply(tod::invert_transform(w2c), V3::Zero());
  for (std::size_t i = 0; i < b.tags.size(); ++i) {
    bool ok = eye.z() > 0.02;  // the printed side faces up
    Eigen::Vector2d uv[4];
    const auto corners = b.corners(i);
    for (int k = 0; k < 4; ++k) ok = ok && in_image(c, w2c, corners[static_cast<std::size_t>(k)], 3, &uv[k]);
    for (int k = 0; k < 4 && ok; ++k) ok = (uv[k] - uv[(k + 1) % 4]).norm() >= 12;
    n += ok;
  }
  return n;
}

// Clutter on the board's texture, 9-16 cm from the object and low enough (2-5 cm) that it seldom
// hides the object from the robot's elevations.
void place_distractors(Scene& scene, int count, std::uint64_t seed) {
  std::mt19937_64 rng(seed * 2654435761ull + 99);
  std::uniform_real_distribution<double> u(0, 1);
  const V3 object = scene.object_to_world.topRightCorner<3, 1>();
  const auto& r = scene.board.texture_region;
  for (int i = 0, tries = 0; i < count && tries < 200; ++tries) {
    Distractor d;
    d.kind = static_cast<Distractor::Kind>(static_cast<int>(u(rng) * 3) % 3);
    const double size = 0.012 + 0.013 * u(rng), height = 0.01 + 0.015 * u(rng);
    d.half = d.kind == Distractor::Kind::sphere ? V3::Constant(size) : V3(size, size * (0.6 + 0.8 * u(rng)), height);
    const double ang = 2 * M_PI * u(rng), dist = 0.09 + 0.07 * u(rng);
    d.centre = V3(object.x() + dist * std::cos(ang), object.y() + dist * std::sin(ang),
                  d.kind == Distractor::Kind::sphere ? size : height);
    const double reach = d.half.head<2>().norm();
    if (d.centre.x() - reach < r[0] || d.centre.x() + reach > r[2] || d.centre.y() - reach < r[1] ||
        d.centre.y() + reach > r[3])
      continue;
    bool clear = true;
    for (const auto& e : scene.distractors)
      clear = clear && (e.centre - d.centre).head<2>().norm() > reach + e.half.head<2>().norm();
    if (!clear) continue;
    const double grey = 40 + 180 * u(rng);
    d.colour = V3(grey * (0.5 + u(rng)), grey * (0.5 + u(rng)), grey * (0.5 + u(rng))).cwiseMin(250);
    scene.distractors.push_back(d);
    ++i;
  }
}

// A wall between the camera and the board would hide everything: each wall goes back past the
// path's camera centres (a booth drawn small for a path that swings wide opens up).
void keep_walls_behind(const std::vector<Eigen::Matrix4d>& poses, Room& room) {
  for (const auto& p : poses) {
    const V3 c = camera_centre(p);
    room.wall_x = std::max(room.wall_x, std::abs(c.x()) + 0.05);
    room.wall_back = std::max(room.wall_back, c.y() + 0.05);
    room.wall_front = std::min(room.wall_front, c.y() - 0.05);
  }
}

Setup prepare(const ScanOptions& o) {
  validate_board(o.board, "board");
  Setup s;
  s.scene.board = o.board;
  s.scene.metres_per_pixel = 0.0005;
  s.scene.board_image = Scene::print_board(o.board, o.texture, o.texture_seed ? o.texture_seed : o.seed,
                                           s.scene.metres_per_pixel, o.look.mat);
  const SceneLook& look = o.look;
  s.scene.table = make_texture(look.table_texture, 512, 512, o.seed + 101);
  // A pale table: blend the texture towards a grey level.
  s.scene.table.convertTo(s.scene.table, -1, look.table_contrast, look.table_level);
  s.scene.shape = Shape(object_kind(o.object), o.params);
  s.scene.light = look.light;
  s.scene.ambient = look.ambient;
  s.scene.light_strength = look.light_strength;
  s.scene.exposure = look.exposure;
  s.scene.ior = look.ior;
  s.scene.haze = look.haze;
  s.scene.absorption = look.absorption;
  s.scene.wall_tint = look.wall_tint;
  s.scene.room = look.room;
  std::mt19937_64 rng(o.seed * 31 + 7);
  std::uniform_real_distribution<double> u(0, 1);
  const auto& r = o.board.texture_region;
  const double yaw = 2 * M_PI * u(rng);
  const double bottom = -s.scene.shape.box_min().z() - 0.002;  // the object's base on the board
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() = Eigen::AngleAxisd(yaw, V3::UnitZ()).toRotationMatrix();
  t.topRightCorner<3, 1>() = V3((r[0] + r[2]) / 2 + 0.02 * (u(rng) - 0.5), (r[1] + r[3]) / 2 + 0.02 * (u(rng) - 0.5),
                                s.scene.shape.kind() == ObjectKind::ball ? s.scene.shape.params().radius : bottom);
  s.scene.object_to_world = t;
  place_distractors(s.scene, look.distractors, o.seed);
  for (const auto& k : s.scene.shape.keypoints()) s.keypoints.push_back(tod::apply(t, k));
  const V3 centre = tod::apply(t, V3::Zero());
  s.poses = robot_trajectory(o.trajectory, o.seed, V3(centre.x(), centre.y(), 0.02));
  keep_walls_behind(s.poses, s.scene.room);
  int best = 0;
  for (const auto& p : s.poses) {
    s.tags_seen.push_back(tags_visible(o.board, o.camera, p));
    best = std::max(best, s.tags_seen.back());
  }
  KP_REQUIRE(best >= 3 || !o.require_tags, "synth: the trajectory never sees 3 tags of the board at once (best ", best,
             " of ", o.board.tags.size(),
             "); move the camera farther (--max-distance), lower the elevation range, "
             "or use a board whose tags fit in the ",
             o.camera.resx, "x", o.camera.resy, " view");
  return s;
}

tod::View view_of(const ScanOptions& o, const Setup& s, const Eigen::Matrix4d& w2c) {
  tod::View v;
  v.camera = o.camera;
  v.world_to_camera = w2c;
  for (const auto& p : s.keypoints) {
    const V3 q = tod::apply(w2c, p);
    const V3 uvd = v.camera.xyz_to_uvd(q);
    v.keypoints.push_back({uvd.x(), uvd.y(), q.z(), in_image(o.camera, w2c, p, 0)});
  }
  return v;
}

// Farthest-point sampling over camera centres: `k` frames, starting after `first`.
std::vector<std::size_t> farthest_frames(const std::vector<Eigen::Matrix4d>& poses, std::size_t first, std::size_t k,
                                         const std::vector<bool>& allowed) {
  std::vector<V3> c;
  for (const auto& p : poses) c.push_back(camera_centre(p));
  std::vector<std::size_t> chosen = farthest_point_sampling(c, first, k + 1, allowed);
  chosen.erase(chosen.begin());  // the frame itself is not its own target
  return chosen;
}

std::string frame_id(std::size_t i) {
  char b[24];  // room for any size_t
  std::snprintf(b, sizeof b, "%06zu", i + 1);
  return b;
}

// The camera on the rendered image (float BGR, 0..255): white balance, vignetting, then sensor
// noise of sd `sd` plus `look.dark_noise` at black fading to none at white.
cv::Mat expose(const cv::Mat& radiance, const SceneLook& look, double sd, std::uint64_t seed) {
  cv::Mat f = radiance.clone();
  const double cx = (f.cols - 1) / 2.0, cy = (f.rows - 1) / 2.0, r2 = cx * cx + cy * cy;
  const bool tinted = look.white_balance != V3(1, 1, 1);
  if (tinted || look.vignette > 0)
    for (int y = 0; y < f.rows; ++y)
      for (int x = 0; x < f.cols; ++x) {
        const double q = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / r2;  // 0 centre, 1 corner
        const double v = 1 - look.vignette * q * q;
        cv::Vec3f& p = f.at<cv::Vec3f>(y, x);
        for (int c = 0; c < 3; ++c) p[c] = static_cast<float>(p[c] * v * look.white_balance[c]);
      }
  if (sd > 0 || look.dark_noise > 0) {
    cv::Mat n(f.size(), CV_32FC3);
    cv::RNG(seed).fill(n, cv::RNG::NORMAL, 0.0, 1.0);
    for (int y = 0; y < f.rows; ++y)
      for (int x = 0; x < f.cols; ++x) {
        cv::Vec3f& p = f.at<cv::Vec3f>(y, x);
        const cv::Vec3f& e = n.at<cv::Vec3f>(y, x);
        const double dark = 1 - std::clamp((p[0] + p[1] + p[2]) / (3 * 255.0), 0.0, 1.0);
        const double s = sd + look.dark_noise * dark;
        for (int c = 0; c < 3; ++c) p[c] = static_cast<float>(p[c] + s * e[c]);
      }
  }
  cv::Mat out;
  f.convertTo(out, CV_8UC3);
  return out;
}

cv::Mat depth_mm(const cv::Mat& depth_m) {
  cv::Mat out;
  depth_m.convertTo(out, CV_16U, 1000.0);
  return out;
}

// What a depth camera at `view` measures before its own noise: the object's surface as if it were
// opaque, and through the glass (the optical path to what lies behind it; nothing at grazing angles).
struct DepthPair {
  cv::Mat opaque, through_glass;  // CV_32F metres, 0 = nothing hit
};
DepthPair render_depths(const Scene& scene, const View& view) {
  Scene opaque = scene;
  opaque.glass = false;
  RenderOptions ro;
  ro.image = false;
  ro.depth = DepthKind::truth;
  DepthPair d;
  d.opaque = render(opaque, view, ro).depth;
  ro.depth = DepthKind::tof;
  d.through_glass = render(scene, view, ro).depth;
  return d;
}

// The stereo pair (and mask) of frame i, motion blur averaged over sub-frames along the path.
struct StereoRender {
  cv::Mat left, right, mask;
};
StereoRender render_stereo(const ScanOptions& o, const Setup& s, std::size_t i, const Scene& scene) {
  const int sub = std::max(1, o.motion_blur);
  cv::Mat acc_l = cv::Mat::zeros(o.camera.resy, o.camera.resx, CV_32FC3), acc_r = acc_l.clone();
  StereoRender out;
  for (int k = 0; k < sub; ++k) {
    Eigen::Matrix4d pose = s.poses[i];
    if (sub > 1) {  // spread the sub-frames over a fifth of the way to the next frame
      const std::size_t j = i + 1 < s.poses.size() ? i + 1 : i - (i > 0);
      const double f = 0.2 * (static_cast<double>(k) / (sub - 1) - 0.5) * (j > i ? 1 : -1);
      const V3 a = tod::apply(tod::invert_transform(s.poses[i]), V3::Zero()),
               b = tod::apply(tod::invert_transform(s.poses[j]), V3::Zero());
      const V3 shift = f * (b - a);
      pose.topRightCorner<3, 1>() -= pose.topLeftCorner<3, 3>() * shift;
    }
    RenderOptions ro;
    ro.lens_blur = o.look.lens_blur;
    const RenderResult l = render(scene, {o.camera, pose}, ro);
    const RenderResult r = render(scene, {o.camera, tod::right_from_left(pose, o.camera.baseline)}, ro);
    cv::Mat fl, fr;
    l.image.convertTo(fl, CV_32FC3);
    r.image.convertTo(fr, CV_32FC3);
    acc_l += fl / sub;
    acc_r += fr / sub;
    if (k == sub / 2) out.mask = l.mask;
  }
  out.left = expose(acc_l, o.look, o.noise, o.seed * 1000003 + i * 2);
  out.right = expose(acc_r, o.look, o.noise, o.seed * 1000003 + i * 2 + 1);
  return out;
}

void write_frame(const ScanOptions& o, const Setup& s, std::size_t i, const fs::path& dir,
                 const std::vector<std::size_t>& proj) {
  const std::string id = frame_id(i);
  const StereoRender st = render_stereo(o, s, i, s.scene);
  tod::write_image(dir / (id + "_L.png"), st.left);
  tod::write_image(dir / (id + "_R.png"), st.right);
  tod::write_image(dir / (id + "_mask.png"), st.mask);
  cv::Mat eroded, border;
  cv::erode(st.mask, eroded, cv::Mat());
  cv::subtract(st.mask, eroded, border);
  tod::write_image(dir / (id + "_border.png"), border);

  tod::FrameLabels left, right;
  left.kp_target = view_of(o, s, s.poses[i]);
  right.kp_target = view_of(o, s, tod::right_from_left(s.poses[i], o.camera.baseline));
  for (std::size_t j : proj) {
    left.proj_targets.push_back(view_of(o, s, s.poses[j]));
    right.proj_targets.push_back(view_of(o, s, tod::right_from_left(s.poses[j], o.camera.baseline)));
  }
  tod::write_labels(dir / (id + "_L.pbtxt"), left);
  tod::write_labels(dir / (id + "_R.pbtxt"), right);

  if (o.opaque_twin) {
    Scene opaque = s.scene;
    opaque.glass = false;
    const StereoRender ot = render_stereo(o, s, i, opaque);
    tod::write_image(dir / "opaque" / (id + "_L.png"), ot.left);
    tod::write_image(dir / "opaque" / (id + "_R.png"), ot.right);
  }
  if (o.depth) {
    Eigen::Matrix4d left_to_depth = Eigen::Matrix4d::Identity();
    left_to_depth.topRightCorner<3, 1>() = -o.depth_camera.offset;
    const DepthPair d = render_depths(s.scene, {o.depth_camera.camera, left_to_depth * s.poses[i]});
    cv::Mat noisy = d.through_glass.clone(), n(noisy.size(), CV_32F), valid;
    cv::RNG(o.seed * 7777 + i).fill(n, cv::RNG::NORMAL, 0.0, 0.002);  // 2 mm sd where valid
    cv::Mat(noisy > 0).convertTo(valid, CV_32F, 1.0 / 255);
    noisy += n.mul(valid);
    tod::write_image(dir / "depth" / (id + "_true.png"), depth_mm(d.opaque));
    tod::write_image(dir / "depth" / (id + "_tof.png"), depth_mm(noisy));
  }
  // Written last: the frame's files are all in place (each one written atomically).
  write_atomically(dir / kDoneFolder / id, [](std::ostream&) {});
}

void write_text(const fs::path& p, const std::string& text) {
  write_atomically(p, [&](std::ostream& out) { out << text; });
}

// Everything a scan's files depend on: an interrupted scan continues only under the same options.
nlohmann::json scan_key(const ScanOptions& o) {
  auto v3 = [](const Eigen::Vector3d& v) { return std::vector<double>{v.x(), v.y(), v.z()}; };
  auto cam = [](const tod::CameraModel& c) {
    return std::vector<double>{c.fx, c.fy, c.cx, c.cy, c.baseline, double(c.resx), double(c.resy)};
  };
  nlohmann::json tags = nlohmann::json::array();
  for (const auto& t : o.board.tags) tags.push_back({t.id, t.center.x(), t.center.y(), t.rotation_deg});
  const auto& tr = o.trajectory;
  const auto& l = o.look;
  const Room& room = l.room;
  nlohmann::json lamps = nlohmann::json::array();
  for (const Lamp& m : room.lamps) lamps.push_back({static_cast<int>(m.wall), m.along, m.height, m.radius, m.strength});
  return {{"object", o.object},
          {"params", {o.params.radius, o.params.height, o.params.wall}},
          {"texture", o.texture},
          {"seed", o.seed},
          {"texture_seed", o.texture_seed},
          {"camera", cam(o.camera)},
          {"board",
           {o.board.family, o.board.tag_size, o.board.size.x(), o.board.size.y(), o.board.texture_region[0],
            o.board.texture_region[1], o.board.texture_region[2], o.board.texture_region[3], tags}},
          {"trajectory",
           {tr.frames, tr.min_distance, tr.max_distance, tr.min_elevation, tr.max_elevation, tr.min_azimuth,
            tr.max_azimuth, tr.jitter_m, tr.roll_deg}},
          {"look",
           {v3(l.light), l.ambient, l.light_strength, l.exposure, l.ior, v3(l.absorption), v3(l.wall_tint),
            l.table_texture, l.table_contrast, l.table_level, l.lens_blur, l.distractors, l.haze}},
          {"mat", {l.mat.contrast, l.mat.level[0], l.mat.level[1], l.mat.level[2]}},
          {"room",
           {room.wall_x, room.wall_back, room.wall_front, room.table.x(), room.table.y(), room.table.z(),
            room.table.w(), room.floor_depth, room.floor_level, lamps}},
          {"camera_look", {v3(l.white_balance), l.vignette, l.dark_noise}},
          {"noise", o.noise},
          {"motion_blur", o.motion_blur},
          {"require_tags", o.require_tags},
          {"clicks", {o.click_views, o.click_noise}},
          {"depth", {o.depth, cam(o.depth_camera.camera), v3(o.depth_camera.offset)}},
          {"opaque_twin", o.opaque_twin}};
}

// The partial folder of an interrupted run with the same options is kept (its finished frames
// are not rendered again, and the temporaries a kill left behind go); anything else starts over.
bool reuse_partial(const fs::path& dir, const nlohmann::json& key) {
  const fs::path key_file = dir / kKeyFile;
  if (!fs::exists(key_file)) return false;
  std::ifstream in(key_file);
  const auto have = nlohmann::json::parse(in, nullptr, false);
  if (have != key) return false;
  std::vector<fs::path> leftovers;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename().string().find(".tmp") != std::string::npos)
      leftovers.push_back(e.path());
  for (const auto& p : leftovers) fs::remove(p);
  return true;
}

}  // namespace

ScanResult make_scan(const ScanOptions& o) {
  KP_REQUIRE(!o.out.empty(), "synth: no output folder");
  KP_REQUIRE(o.overwrite || !fs::exists(o.out) || fs::is_empty(o.out), "synth: ", o.out.string(),
             " exists and is not empty; choose another --out or pass --overwrite");
  const auto t0 = std::chrono::steady_clock::now();
  const Setup s = prepare(o);
  const fs::path dir = o.out.string() + ".partial";
  const nlohmann::json key = scan_key(o);
  if (o.overwrite || !reuse_partial(dir, key)) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    write_text(dir / kKeyFile, key.dump() + "\n");
  }
  fs::create_directories(dir / kDoneFolder);
  if (o.depth) fs::create_directories(dir / "depth");
  if (o.opaque_twin) fs::create_directories(dir / "opaque");
  const std::size_t n = s.poses.size();
  std::vector<std::size_t> todo;  // the frames an interrupted run did not finish
  for (std::size_t i = 0; i < n; ++i)
    if (!fs::exists(dir / kDoneFolder / frame_id(i))) todo.push_back(i);
  const std::size_t finished = n - todo.size();

  // Projection targets: each frame's 6 farthest other frames.
  std::vector<bool> all(n, true);
  std::vector<std::vector<std::size_t>> proj(n);
  for (std::size_t i = 0; i < n; ++i) proj[i] = farthest_frames(s.poses, i, std::min<std::size_t>(6, n - 1), all);

  if (o.progress && finished > 0) o.progress(static_cast<int>(finished), static_cast<int>(n));
  try {
    parallel_for(
        todo.size(), o.threads, [&](std::size_t k) { write_frame(o, s, todo[k], dir, proj[todo[k]]); },
        [&](std::size_t done, std::size_t) {
          if (o.progress) o.progress(static_cast<int>(finished + done), static_cast<int>(n));
        });
  } catch (const std::exception& e) {
    // The finished frames stay: the same command continues from them.
    throw Error(detail::concat("synth: ", e.what(), " (the frames finished so far are kept in ", dir.string(),
                               "; the same command continues from them)"));
  }

  tod::write_data_params(dir / "data_params.pbtxt",
                         {o.camera.resx, o.camera.resy, static_cast<int>(s.keypoints.size()), o.camera});
  write_board(dir / "board.yaml", o.board);
  write_cad(dir / "object.obj", s.scene.shape, 1000, o.seed);

  // Simulated clicks on the views `keypose label select` picks (core's views_to_click over the
  // frames with 3 or more tags in view, the ones label detect poses), so that the labeling page,
  // which offers the selected views, accepts them; once they were other views, which it refused.
  std::vector<bool> posable(n);
  std::vector<Eigen::Vector3d> centres;
  for (std::size_t i = 0; i < n; ++i) {
    posable[i] = s.tags_seen[i] >= 3;
    centres.push_back(camera_centre(s.poses[i]));
  }
  nlohmann::json clicks{{"format", "keypose-clicks"},
                        {"version", 1},
                        {"keypoints", s.keypoints.size()},
                        {"views", nlohmann::json::array()}};
  if (o.click_views > 0) {
    const std::vector<std::size_t> views = views_to_click(centres, static_cast<std::size_t>(o.click_views), posable);
    std::mt19937_64 rng(o.seed * 424243);
    std::normal_distribution<double> noise(0, o.click_noise);
    for (std::size_t i : views) {
      nlohmann::json pts = nlohmann::json::array();
      for (const auto& p : s.keypoints) {
        Eigen::Vector2d uv;
        in_image(o.camera, s.poses[i], p, 0, &uv);
        pts.push_back({uv.x() + noise(rng), uv.y() + noise(rng)});
      }
      clicks["views"].push_back({{"frame", frame_id(i)}, {"image", "left"}, {"points", pts}});
    }
  }
  write_text(dir / "clicks.json", clicks.dump(2) + "\n");

  nlohmann::json truth{
      {"format", "keypose-synth-truth"},
      {"object", o.object},
      {"texture", o.texture},
      {"seed", o.seed},
      {"texture_seed", o.texture_seed ? o.texture_seed : o.seed},
      {"mat_tone",
       {{"contrast", o.look.mat.contrast}, {"level", {o.look.mat.level[0], o.look.mat.level[1], o.look.mat.level[2]}}}},
      {"object_params",
       {{"radius", s.scene.shape.params().radius},
        {"height", s.scene.shape.params().height},
        {"wall", s.scene.shape.params().wall}}},
      {"object_to_world", flat(s.scene.object_to_world)},
      {"frames", nlohmann::json::array()}};
  for (const auto& k : s.keypoints) truth["keypoints_world"].push_back({k.x(), k.y(), k.z()});
  for (std::size_t i = 0; i < n; ++i)
    truth["frames"].push_back(
        {{"id", frame_id(i)}, {"world_to_left", flat(s.poses[i])}, {"tags_seen", s.tags_seen[i]}});
  write_text(dir / "truth.json", truth.dump(2) + "\n");
  if (o.depth) {
    const auto& c = o.depth_camera.camera;
    nlohmann::json d{
        {"fx", c.fx},
        {"fy", c.fy},
        {"cx", c.cx},
        {"cy", c.cy},
        {"resx", c.resx},
        {"resy", c.resy},
        {"depth_in_left", {o.depth_camera.offset.x(), o.depth_camera.offset.y(), o.depth_camera.offset.z()}},
        {"units", "millimetres, 16-bit PNG, 0 = invalid"},
        {"true", "NNNNNN_true.png: the object opaque"},
        {"tof", "NNNNNN_tof.png: time-of-flight-like on glass (invalid at grazing angles, else the background)"}};
    write_text(dir / "depth" / "camera.json", d.dump(2) + "\n");
  }
  fs::remove_all(dir / kDoneFolder);
  fs::remove(dir / kKeyFile);
  if (fs::exists(o.out)) fs::remove_all(o.out);
  fs::create_directories(fs::absolute(o.out).parent_path());
  fs::rename(dir, o.out);
  add_object_free_frames(o);
  add_registered_depth(o);
  ScanResult r;
  r.frames = static_cast<int>(n);
  r.tags_seen = s.tags_seen;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

int add_registered_depth(const ScanOptions& o) {
  if (!o.registered_depth) return 0;
  KP_REQUIRE(fs::exists(o.out / "data_params.pbtxt"), "synth: ", o.out.string(),
             " holds no finished scan to render registered depth of");
  const Setup s = prepare(o);
  std::vector<std::size_t> todo;  // each file is written atomically: a frame with both is done
  for (std::size_t i = 0; i < s.poses.size(); ++i)
    if (!fs::exists(tod::depth_path(o.out, frame_id(i), tod::DepthSource::opaque)) ||
        !fs::exists(tod::depth_path(o.out, frame_id(i), tod::DepthSource::sensor)))
      todo.push_back(i);
  prepare_exr_codec();  // before the threads (it sets an environment variable)
  parallel_for(todo.size(), o.threads, [&](std::size_t k) {
    const std::size_t i = todo[k];
    const std::string id = frame_id(i);
    const DepthPair d = render_depths(s.scene, {o.camera, s.poses[i]});
    tod::write_depth(tod::depth_path(o.out, id, tod::DepthSource::opaque),
                     sense_depth(d.opaque, o.sensor, o.seed * 7919 + i * 2));
    tod::write_depth(tod::depth_path(o.out, id, tod::DepthSource::sensor),
                     sense_depth(d.through_glass, o.sensor, o.seed * 7919 + i * 2 + 1, d.opaque));
  });
  return static_cast<int>(todo.size());
}

int add_object_free_frames(const ScanOptions& o) {
  const fs::path done = o.out / kObjectFreeFolder;
  if (o.object_free_frames <= 0 || fs::exists(done)) return 0;
  KP_REQUIRE(fs::exists(o.out / "data_params.pbtxt"), "synth: ", o.out.string(),
             " holds no finished scan to render object-free frames of");
  const Setup s = prepare(o);
  std::vector<std::size_t> all(s.poses.size());
  std::iota(all.begin(), all.end(), std::size_t{0});
  const std::vector<std::size_t> frames = spread_evenly(all, static_cast<std::size_t>(o.object_free_frames));
  Scene empty = s.scene;
  empty.object = false;
  const fs::path dir = o.out / (std::string(kObjectFreeFolder) + ".partial");
  fs::create_directories(dir);
  parallel_for(frames.size(), o.threads, [&](std::size_t k) {
    const std::string id = frame_id(frames[k]);
    if (fs::exists(dir / (id + "_R.png"))) return;  // an interrupted run's (each image is written atomically)
    const StereoRender st = render_stereo(o, s, frames[k], empty);
    tod::write_image(dir / (id + "_L.png"), st.left);
    tod::write_image(dir / (id + "_R.png"), st.right);
  });
  fs::rename(dir, done);
  return static_cast<int>(frames.size());
}

double time_stereo_frame(const ScanOptions& o, int frames) {
  ScanOptions q = o;
  q.trajectory.frames = std::max(frames, 1);
  const Setup s = prepare(q);
  const auto t0 = std::chrono::steady_clock::now();
  parallel_for(static_cast<std::size_t>(frames), o.threads, [&](std::size_t i) { render_stereo(q, s, i, s.scene); });
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / frames;
}

}  // namespace kp::synth
