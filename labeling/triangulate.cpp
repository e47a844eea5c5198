#include "labeling/triangulate.h"

#include <ceres/ceres.h>

#include <cmath>

#include "core/error.h"
#include "core/geometry.h"
#include "core/json_yaml.h"

namespace kp::label {

namespace {

struct ClickResidual {
  Eigen::Matrix4d w2c;
  Eigen::Vector2d pixel;
  double fx, fy, cx, cy;
  template <class T>
  bool operator()(const T* x, T* r) const {
    T p[3];
    for (int i = 0; i < 3; ++i) p[i] = T(w2c(i, 0)) * x[0] + T(w2c(i, 1)) * x[1] + T(w2c(i, 2)) * x[2] + T(w2c(i, 3));
    r[0] = T(fx) * p[0] / p[2] + T(cx) - T(pixel.x());
    r[1] = T(fy) * p[1] / p[2] + T(cy) - T(pixel.y());
    return true;
  }
};

}  // namespace

Eigen::Vector2d project_world(const tod::CameraModel& c, const Eigen::Matrix4d& w2c, const Eigen::Vector3d& x) {
  return kp::project(c, Eigen::Vector3d(w2c.topLeftCorner<3, 3>() * x + w2c.topRightCorner<3, 1>()));
}

Eigen::Vector3d triangulate_point(const std::vector<Observation>& obs, const tod::CameraModel& cam,
                                  std::vector<double>* residuals, Eigen::Matrix3d* covariance) {
  KP_REQUIRE(obs.size() >= 2, "triangulate: a point needs at least 2 views, got ", obs.size());
  // Linear start: u (p3 . X) - (p1 . X) = 0, v (p3 . X) - (p2 . X) = 0 in normalised coordinates.
  Eigen::MatrixXd a(2 * obs.size(), 4);
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const Eigen::Matrix<double, 3, 4> p = obs[i].world_to_camera.topRows<3>();
    const double x = (obs[i].pixel.x() - cam.cx) / cam.fx, y = (obs[i].pixel.y() - cam.cy) / cam.fy;
    a.row(static_cast<Eigen::Index>(2 * i)) = x * p.row(2) - p.row(0);
    a.row(static_cast<Eigen::Index>(2 * i + 1)) = y * p.row(2) - p.row(1);
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  double x[3] = {h.x() / h.w(), h.y() / h.w(), h.z() / h.w()};
  ceres::Problem problem;
  for (const auto& o : obs)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ClickResidual, 2, 3>(
                                 new ClickResidual{o.world_to_camera, o.pixel, cam.fx, cam.fy, cam.cx, cam.cy}),
                             new ceres::CauchyLoss(2.0), x);
  ceres::Solver::Options opt;
  opt.linear_solver_type = ceres::DENSE_QR;
  opt.max_num_iterations = 100;
  ceres::Solver::Summary summary;
  ceres::Solve(opt, &problem, &summary);
  const Eigen::Vector3d point(x[0], x[1], x[2]);
  double sq = 0;
  if (residuals) residuals->clear();
  for (const auto& o : obs) {
    const double e = (project_world(cam, o.world_to_camera, point) - o.pixel).norm();
    sq += e * e;
    if (residuals) residuals->push_back(e);
  }
  if (covariance) {
    ceres::Covariance::Options copt;
    ceres::Covariance cov(copt);
    const std::vector<std::pair<const double*, const double*>> blocks{{x, x}};
    *covariance = Eigen::Matrix3d::Constant(std::nan(""));
    if (cov.Compute(blocks, &problem)) {
      double c[9];
      cov.GetCovarianceBlock(x, x, c);
      // Scale by the residual variance (2 equations per view, 3 unknowns); with exactly two
      // views there is one degree of freedom.
      const double dof = std::max(1.0, 2.0 * static_cast<double>(obs.size()) - 3.0);
      *covariance = Eigen::Map<Eigen::Matrix3d>(c) * (sq / dof);
    }
  }
  return point;
}

TriangulateReport triangulate(const Clicks& clicks, const DetectReport& poses, const tod::CameraModel& cam,
                              double threshold) {
  KP_REQUIRE(threshold > 0, "triangulate: the RMSE threshold must be positive, got ", threshold);
  TriangulateReport r;
  r.threshold_px = threshold;
  for (const auto& v : clicks.views) {
    const FramePoses* f = poses.find(v.frame);
    if (!f || !f->ok) r.unposed.push_back(v.frame + (f ? " (" + f->rejected + ")" : " (not in the scan)"));
  }
  for (int k = 0; k < clicks.keypoints; ++k) {
    KeypointEstimate e;
    e.index = k;
    std::vector<Observation> obs;
    for (const auto& v : clicks.views) {
      const FramePoses* f = poses.find(v.frame);
      if (!f || !f->ok || !v.points[static_cast<std::size_t>(k)]) continue;
      const Eigen::Matrix4d w2c = v.right ? tod::right_from_left(f->world_to_left, cam.baseline) : f->world_to_left;
      obs.push_back({w2c, *v.points[static_cast<std::size_t>(k)]});
      e.views.push_back({v.frame, v.right, 0});
    }
    if (obs.size() < 2) {
      e.problem = detail::concat("keypoint ", k, " is clicked in ", obs.size(),
                                 " posed view(s); it needs at least 2 to triangulate");
      r.keypoints.push_back(e);
      continue;
    }
    std::vector<double> res;
    Eigen::Matrix3d cov;
    e.world = triangulate_point(obs, cam, &res, &cov);
    double sq = 0;
    for (std::size_t i = 0; i < res.size(); ++i) {
      e.views[i].residual_px = res[i];
      sq += res[i] * res[i];
    }
    e.rmse_px = std::sqrt(sq / static_cast<double>(res.size()));
    if (cov.allFinite()) {
      e.sigma_mm = 1000 * cov.diagonal().cwiseMax(0).cwiseSqrt();
      e.sigma_max_mm =
          1000 * std::sqrt(std::max(0.0, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues().maxCoeff()));
    }
    e.ok = true;
    r.keypoints.push_back(e);
  }
  r.accepted = true;
  for (const auto& e : r.keypoints) {
    if (!e.ok) {
      r.accepted = false;
      if (r.rejection.empty()) r.rejection = e.problem;
      continue;
    }
    if (e.rmse_px > threshold && r.rejection.empty()) {
      const auto worst = std::max_element(e.views.begin(), e.views.end(),
                                          [](const auto& a, const auto& b) { return a.residual_px < b.residual_px; });
      r.accepted = false;
      r.rejection = detail::concat("keypoint ", e.index, " has a reprojection RMSE of ", e.rmse_px, " px (threshold ",
                                   threshold, " px); its worst view is frame ", worst->frame,
                                   worst->right ? " (right)" : "", " at ", worst->residual_px, " px: check that click");
    }
  }
  return r;
}

nlohmann::json report_json(const TriangulateReport& r) {
  nlohmann::json j{{"step", "triangulate"},
                   {"threshold_px", r.threshold_px},
                   {"accepted", r.accepted},
                   {"rmse_definition",
                    "per keypoint: sqrt(mean over its clicked views of the squared 2D distance (px) "
                    "between the click and the triangulated point projected into that view)"},
                   {"unposed_clicked_frames", r.unposed},
                   {"keypoints", nlohmann::json::array()}};
  if (!r.rejection.empty()) j["rejection"] = r.rejection;
  for (const auto& e : r.keypoints) {
    nlohmann::json v = nlohmann::json::array();
    for (const auto& w : e.views)
      v.push_back({{"frame", w.frame}, {"image", w.right ? "right" : "left"}, {"residual_px", w.residual_px}});
    nlohmann::json k{{"index", e.index}, {"ok", e.ok}, {"views", v}};
    if (e.ok) {
      k["world"] = {e.world.x(), e.world.y(), e.world.z()};
      k["rmse_px"] = e.rmse_px;
      k["sigma_mm"] = {e.sigma_mm.x(), e.sigma_mm.y(), e.sigma_mm.z()};
      k["sigma_max_mm"] = e.sigma_max_mm;
    } else {
      k["problem"] = e.problem;
    }
    j["keypoints"].push_back(k);
  }
  return j;
}

TriangulateReport triangulate_from_json(const nlohmann::json& j, const std::string& where) {
  TriangulateReport r;
  try {
    KP_REQUIRE(j.at("step") == "triangulate", where, ": not a triangulate report");
    r.threshold_px = j.at("threshold_px");
    r.accepted = j.at("accepted");
    r.rejection = j.value("rejection", "");
    for (const auto& k : j.at("keypoints")) {
      KeypointEstimate e;
      e.index = static_cast<int>(json_int(k, "index", where, 0, 1023));
      e.ok = k.at("ok");
      if (e.ok) {
        e.world = Eigen::Vector3d(k.at("world")[0].get<double>(), k.at("world")[1].get<double>(),
                                  k.at("world")[2].get<double>());
        e.rmse_px = k.at("rmse_px");
      } else {
        e.problem = k.value("problem", "");
      }
      r.keypoints.push_back(e);
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(detail::concat(where, ": malformed triangulate report (", e.what(), ")"));
  }
  return r;
}

}  // namespace kp::label
