#include "labeling/bop_export.h"

#include <charconv>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_yaml.h"
#include "keypose/data/cad.h"
#include "keypose/data/image_io.h"
#include "keypose/data/tod_io.h"

namespace kp::label {

namespace fs = std::filesystem;

namespace {

std::string six_digits(int id) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%06d", id);
  return buf;
}

int image_id(const std::string& frame_id, const fs::path& dir) {
  int id = -1;
  const auto [end, err] = std::from_chars(frame_id.data(), frame_id.data() + frame_id.size(), id);
  KP_REQUIRE(err == std::errc() && end == frame_id.data() + frame_id.size() && id >= 0, dir.string(), ": frame '",
             frame_id, "' is not a number; BOP image ids are the frame numbers");
  return id;
}

void write_json(const fs::path& path, const nlohmann::json& j) {
  write_atomically(path, [&](std::ostream& out) { out << j.dump(2) << "\n"; });
}

// Row-major, as BOP stores 3x3 matrices.
std::vector<double> rows(const Eigen::Matrix3d& m) {
  std::vector<double> v;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) v.push_back(m(r, c));
  return v;
}

// models/obj_NNNNNN.ply and its entry of models_info.json (mm).
void write_model(const CadModel& cad, const fs::path& models, int obj_id) {
  fs::create_directories(models);
  const fs::path ply = models / ("obj_" + six_digits(obj_id) + ".ply");
  write_atomically(ply, [&](std::ostream& out) {
    out << "ply\nformat ascii 1.0\ncomment KeyPose: " << cad.name << " surface points (mm)\nelement vertex "
        << cad.surface.size() << "\nproperty float x\nproperty float y\nproperty float z\nelement face 0\n"
        << "property list uchar int vertex_indices\nend_header\n";
    for (const auto& p : cad.surface) out << 1000 * p.x() << " " << 1000 * p.y() << " " << 1000 * p.z() << "\n";
  });
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  double diameter = 0;
  for (std::size_t i = 0; i < cad.surface.size(); ++i) {
    lo = lo.cwiseMin(cad.surface[i]);
    hi = hi.cwiseMax(cad.surface[i]);
    for (std::size_t j = i + 1; j < cad.surface.size(); ++j)
      diameter = std::max(diameter, (cad.surface[i] - cad.surface[j]).norm());
  }
  nlohmann::json info{{"diameter", 1000 * diameter},    {"min_x", 1000 * lo.x()},
                      {"min_y", 1000 * lo.y()},         {"min_z", 1000 * lo.z()},
                      {"size_x", 1000 * (hi - lo).x()}, {"size_y", 1000 * (hi - lo).y()},
                      {"size_z", 1000 * (hi - lo).z()}};
  if (cad.keypoints.size() == 2) {
    // Two keypoints fix the object up to a spin about their line (the pose fit picks the smallest
    // rotation), so the poses are only meaningful up to that symmetry: BOP's metrics must know it.
    const Eigen::Vector3d axis = (cad.keypoints[1] - cad.keypoints[0]).normalized();
    const Eigen::Vector3d offset = 1000 * cad.keypoints[0];
    info["symmetries_continuous"] = {
        {{"axis", {axis.x(), axis.y(), axis.z()}}, {"offset", {offset.x(), offset.y(), offset.z()}}}};
  }
  const fs::path info_file = models / "models_info.json";
  nlohmann::json all = fs::exists(info_file) ? read_json_file(info_file, "BOP models_info") : nlohmann::json::object();
  KP_REQUIRE(all.is_object(), info_file.string(), ": not a JSON object of models");
  all[std::to_string(obj_id)] = info;
  write_json(info_file, all);
}

}  // namespace

BopExportReport export_bop(const BopExportOptions& o) {
  KP_REQUIRE(o.scene_id >= 0 && o.obj_id >= 1, "export-bop: scene id ", o.scene_id, " and object id ", o.obj_id,
             " must be >= 0 and >= 1");
  KP_REQUIRE(!o.split.empty() && o.split.find('/') == std::string::npos, "export-bop: split '", o.split,
             "' must be a plain folder name (test, train, val)");
  const tod::Sequence seq = tod::read_sequence(o.sequence);
  KP_REQUIRE(!seq.frames.empty(), o.sequence.string(), ": no frames");
  const CadModel cad = read_cad(o.cad);
  const tod::CameraModel& cam = seq.params.camera;
  // One image size per BOP dataset: camera.json names it, and a scene of another size is refused
  // (it once rewrote camera.json for the scenes already there). Intrinsics may differ per
  // scene: each image's cam_K in scene_camera.json carries its own.
  const fs::path camera_file = o.out / "camera.json";
  if (fs::exists(camera_file)) {
    const nlohmann::json c = read_json_file(camera_file, "the BOP dataset's camera.json");
    KP_REQUIRE(c.value("width", -1) == cam.resx && c.value("height", -1) == cam.resy, camera_file.string(),
               " describes ", c.value("width", -1), "x", c.value("height", -1), " images, ", o.sequence.string(),
               " holds ", cam.resx, "x", cam.resy,
               " ones; a BOP dataset has one image size: export into another --out");
  }

  // Everything about the scene first: a sequence that cannot be exported writes nothing.
  nlohmann::json scene_camera = nlohmann::json::object(), scene_gt = nlohmann::json::object();
  BopExportReport report;
  std::vector<std::pair<fs::path, std::string>> rgb, depth;  // source, image id
  for (const auto& f : seq.frames) {
    const std::string id = std::to_string(image_id(f.id, o.sequence));
    const tod::View& v = f.left.kp_target;
    KP_REQUIRE(v.keypoints.size() == cad.keypoints.size(), f.left_labels_file.string(), ": ", v.keypoints.size(),
               " keypoints, but ", o.cad.string(), " has ", cad.keypoints.size());
    std::vector<Eigen::Vector3d> pts;
    for (std::size_t i = 0; i < v.keypoints.size(); ++i) pts.push_back(v.camera_point(i));
    const Pose pose = fit_pose(cad, pts);
    report.worst_fit_rms_mm = std::max(report.worst_fit_rms_mm, 1000 * pose.rms_m);
    const Eigen::Matrix4d& m2c = pose.object_to_camera;
    scene_gt[id] = {{{"cam_R_m2c", rows(m2c.topLeftCorner<3, 3>())},
                     {"cam_t_m2c", {1000 * m2c(0, 3), 1000 * m2c(1, 3), 1000 * m2c(2, 3)}},
                     {"obj_id", o.obj_id}}};
    const Eigen::Matrix4d& w2c = v.world_to_camera;
    scene_camera[id] = {{"cam_K", rows(cam.K())},
                        {"depth_scale", 1.0},
                        {"cam_R_w2c", rows(w2c.topLeftCorner<3, 3>())},
                        {"cam_t_w2c", {1000 * w2c(0, 3), 1000 * w2c(1, 3), 1000 * w2c(2, 3)}}};
    rgb.emplace_back(f.left_image, six_digits(std::stoi(id)));
    if (!o.depth_dir.empty()) {
      const fs::path d = o.depth_dir / (f.id + ".png");
      if (fs::exists(d)) {
        const cv::Mat im = read_image(d, ImageMode::unchanged, "the depth image");
        KP_REQUIRE(im.type() == CV_16UC1, d.string(),
                   ": depth must be a 16-bit one-channel PNG (mm), as label "
                   "warp-depth writes");
        KP_REQUIRE(im.cols == cam.resx && im.rows == cam.resy, d.string(), ": ", im.cols, "x", im.rows,
                   ", the camera is ", cam.resx, "x", cam.resy);
        depth.emplace_back(d, six_digits(std::stoi(id)));
      }
    }
  }

  const fs::path split_dir = o.out / o.split, scene_dir = split_dir / six_digits(o.scene_id);
  KP_REQUIRE(o.overwrite || !fs::exists(scene_dir), scene_dir.string(),
             " exists; give another --scene-id, or --overwrite to replace it");
  const fs::path staging = split_dir / ("." + six_digits(o.scene_id) + ".partial");
  fs::remove_all(staging);
  fs::create_directories(staging / "rgb");
  for (const auto& [src, name] : rgb) fs::copy_file(src, staging / "rgb" / (name + ".png"));
  if (!depth.empty()) fs::create_directories(staging / "depth");
  for (const auto& [src, name] : depth) fs::copy_file(src, staging / "depth" / (name + ".png"));
  write_json(staging / "scene_camera.json", scene_camera);
  write_json(staging / "scene_gt.json", scene_gt);
  write_model(cad, o.out / "models", o.obj_id);
  if (!fs::exists(camera_file))
    write_json(camera_file, {{"cx", cam.cx},
                             {"cy", cam.cy},
                             {"fx", cam.fx},
                             {"fy", cam.fy},
                             {"width", cam.resx},
                             {"height", cam.resy},
                             {"depth_scale", 1.0}});
  fs::remove_all(scene_dir);
  fs::rename(staging, scene_dir);
  report.scene_dir = scene_dir;
  report.images = static_cast<int>(rgb.size());
  report.depth_images = static_cast<int>(depth.size());
  return report;
}

}  // namespace kp::label
