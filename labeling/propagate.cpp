#include "labeling/propagate.h"

#include <opencv2/imgproc.hpp>
#include <set>

#include "core/error.h"
#include "core/geometry.h"
#include "keypose/data/tod_io.h"

namespace kp::label {

namespace fs = std::filesystem;

tod::View project_view(const tod::CameraModel& c, const Eigen::Matrix4d& w2c, const std::vector<Eigen::Vector3d>& pts) {
  tod::View v;
  v.camera = c;
  v.world_to_camera = w2c;
  for (const auto& p : pts) {
    const Eigen::Vector3d q = tod::apply(w2c, p);
    const Eigen::Vector3d uvd = c.xyz_to_uvd(q);
    const bool inside = q.z() > 0 && uvd.x() >= 0 && uvd.y() >= 0 && uvd.x() <= c.resx - 1 && uvd.y() <= c.resy - 1;
    v.keypoints.push_back({uvd.x(), uvd.y(), q.z(), inside});
  }
  return v;
}

namespace {

// The object's silhouette in a view: CAD surface points, each a disc of about 2 mm, closed.
cv::Mat silhouette(const CadModel& cad, const Eigen::Matrix4d& object_to_camera, const tod::CameraModel& c) {
  cv::Mat m = cv::Mat::zeros(c.resy, c.resx, CV_8UC1);
  for (const auto& s : cad.surface) {
    const Eigen::Vector3d q = tod::apply(object_to_camera, s);
    if (q.z() <= 0) continue;
    const Eigen::Vector2d uv = project(c, q);
    const cv::Point2d p(uv.x(), uv.y());
    const int r = std::max(1, static_cast<int>(std::lround(c.fx * 0.002 / q.z())));
    cv::circle(m, p, r, cv::Scalar(255), cv::FILLED);
  }
  cv::morphologyEx(m, m, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, {7, 7}));
  return m;
}

}  // namespace

PropagateResult propagate(const ScanInput& scan, const DetectReport& poses, const TriangulateReport& points,
                          const Clicks& clicks, const PropagateOptions& o) {
  KP_REQUIRE(points.accepted, "propagate: the triangulation was rejected (", points.rejection,
             "); fix the clicks and triangulate again");
  KP_REQUIRE(!o.out.empty(), "propagate: no output folder");
  KP_REQUIRE(o.overwrite || !fs::exists(o.out) || fs::is_empty(o.out), "propagate: ", o.out.string(),
             " exists and is not empty; choose another folder or pass --overwrite");
  std::vector<Eigen::Vector3d> world;
  for (const auto& k : points.keypoints) world.push_back(k.world);
  std::optional<Pose> object;
  if (o.cad) {
    KP_REQUIRE(o.cad->keypoints.size() == world.size(), "propagate: the CAD file has ", o.cad->keypoints.size(),
               " keypoints, the labels ", world.size());
    object = fit_pose(*o.cad, world);  // object to world
  }
  // Projection targets: the clicked (posed) views, each once.
  std::vector<const FramePoses*> proj;
  std::set<std::string> seen;
  for (const auto& v : clicks.views) {
    const FramePoses* f = poses.find(v.frame);
    if (f && f->ok && seen.insert(v.frame).second) proj.push_back(f);
  }
  const fs::path dir = o.out.string() + ".partial";
  fs::remove_all(dir);
  fs::create_directories(dir);
  PropagateResult r;
  const auto& cam = scan.camera;
  int done = 0, total = poses.posed();
  try {
    for (const auto& f : poses.frames) {
      if (!f.ok) continue;
      const ScanFrame* sf = scan.find(f.id);
      KP_REQUIRE(sf, "propagate: frame ", f.id, " of the detect report is not in ", scan.dir.string());
      tod::FrameLabels left, right;
      left.kp_target = project_view(cam, f.world_to_left, world);
      const Eigen::Matrix4d w2r = tod::right_from_left(f.world_to_left, cam.baseline);
      right.kp_target = project_view(cam, w2r, world);
      for (const auto* p : proj) {
        if (p->id == f.id) continue;
        left.proj_targets.push_back(project_view(cam, p->world_to_left, world));
        right.proj_targets.push_back(project_view(cam, tod::right_from_left(p->world_to_left, cam.baseline), world));
      }
      for (const auto& k : left.kp_target.keypoints) r.keypoints_outside += !k.visible;
      fs::copy_file(sf->left, dir / (f.id + "_L.png"));
      fs::copy_file(sf->right, dir / (f.id + "_R.png"));
      tod::write_labels(dir / (f.id + "_L.pbtxt"), left);
      tod::write_labels(dir / (f.id + "_R.pbtxt"), right);
      if (object) {
        const cv::Mat mask = silhouette(*o.cad, f.world_to_left * object->object_to_camera, cam);
        cv::Mat eroded, border;
        cv::erode(mask, eroded, cv::Mat());
        cv::subtract(mask, eroded, border);
        tod::write_image(dir / (f.id + "_mask.png"), mask);
        tod::write_image(dir / (f.id + "_border.png"), border);
      }
      ++r.frames;
      if (o.progress) o.progress(++done, total);
    }
    tod::write_data_params(dir / "data_params.pbtxt", {cam.resx, cam.resy, static_cast<int>(world.size()), cam});
    tod::write_sequence_object(dir, o.object.empty() ? tod::scan_object_name(scan.dir) : o.object);
  } catch (...) {
    fs::remove_all(dir);
    throw;
  }
  if (fs::exists(o.out)) fs::remove_all(o.out);
  fs::rename(dir, o.out);
  return r;
}

}  // namespace kp::label
