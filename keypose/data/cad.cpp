#include "keypose/data/cad.h"

#include <Eigen/Geometry>
#include <fstream>
#include <map>
#include <sstream>

#include "core/error.h"

namespace kp {

CadModel read_cad(const std::filesystem::path& obj) {
  std::ifstream in(obj);
  KP_REQUIRE(in, obj.string(), ": cannot open the CAD keypoint file");
  CadModel m;
  m.name = obj.stem().string();
  std::map<std::string, std::vector<Eigen::Vector3d>> groups;
  std::string group = "mesh", line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream ss(line);
    std::string tag;
    if (!(ss >> tag) || tag[0] == '#') continue;
    if (tag == "o" || tag == "g") {
      ss >> group;
    } else if (tag == "v") {
      Eigen::Vector3d v;
      KP_REQUIRE(static_cast<bool>(ss >> v.x() >> v.y() >> v.z()), obj.string(), ":", line_no,
                 ": a vertex needs x y z");
      groups[group].push_back(v);
    }
  }
  for (const auto& [name, vs] : groups) {
    if (name.rfind("kp.", 0) == 0) {
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      for (const auto& v : vs) c += v;
      m.keypoints.push_back(c / static_cast<double>(vs.size()));  // map order: kp.000, kp.001, ...
    } else {
      m.surface.insert(m.surface.end(), vs.begin(), vs.end());
    }
  }
  KP_REQUIRE(!m.keypoints.empty(), obj.string(), ": no keypoint objects (kp.000, kp.001, ...); not a KeyPose CAD file");
  return m;
}

Pose fit_pose(const CadModel& cad, const std::vector<Eigen::Vector3d>& pts) {
  KP_REQUIRE(pts.size() == cad.keypoints.size(), "pose: ", pts.size(), " predicted keypoints for a CAD model (",
             cad.name, ") with ", cad.keypoints.size());
  const auto n = static_cast<Eigen::Index>(pts.size());
  Eigen::Matrix3Xd src(3, n), dst(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    src.col(i) = cad.keypoints[static_cast<std::size_t>(i)];
    dst.col(i) = pts[static_cast<std::size_t>(i)];
  }
  Pose p;
  if (n == 1) {  // a point: translation only
    p.object_to_camera.topRightCorner<3, 1>() = dst.col(0) - src.col(0);
  } else {
    p.object_to_camera = Eigen::umeyama(src, dst, false);
  }
  double sq = 0;
  for (Eigen::Index i = 0; i < n; ++i)
    sq += ((p.object_to_camera.topLeftCorner<3, 3>() * src.col(i) + p.object_to_camera.topRightCorner<3, 1>()) -
           dst.col(i))
              .squaredNorm();
  p.rms_m = std::sqrt(sq / static_cast<double>(n));
  if (n >= 3) {
    const Eigen::Matrix3Xd centred = src.colwise() - src.rowwise().mean();
    const Eigen::JacobiSVD<Eigen::Matrix3Xd> svd(centred);
    p.determined = svd.singularValues()(1) > 1e-6;
  }
  return p;
}

}  // namespace kp
