#include "labeling/detect.h"

#include <apriltag/apriltag.h>
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Geometry>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <thread>

#include "core/error.h"
#include "core/geometry.h"
#include "core/json_yaml.h"
#include "core/parallel.h"
#include "keypose/data/image_io.h"

namespace kp::label {

namespace {

cv::Mat camera_matrix(const tod::CameraModel& c) {
  return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}

Eigen::Matrix4d pose_from(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d re;
  cv::cv2eigen(r, re);
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() = re;
  t.topRightCorner<3, 1>() = Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  return t;
}

// World corner points and observed pixels of the board tags among `tags`.
void correspondences(const Board& b, const std::vector<TagObservation>& tags, std::vector<cv::Point3d>& obj,
                     std::vector<cv::Point2d>& img) {
  for (const auto& t : tags) {
    const BoardTag* bt = b.find(t.id);
    if (!bt) continue;
    const auto corners = b.corners(static_cast<std::size_t>(bt - b.tags.data()));
    for (int c = 0; c < 4; ++c) {
      const auto& w = corners[static_cast<std::size_t>(c)];
      obj.emplace_back(w.x(), w.y(), w.z());
      img.emplace_back(t.corners[static_cast<std::size_t>(c)].x(), t.corners[static_cast<std::size_t>(c)].y());
    }
  }
}

struct CornerResidual {
  Eigen::Vector3d world;
  Eigen::Vector2d observed;
  double fx, fy, cx, cy, shift;  // shift: x translation of this camera from the left (-baseline for the right)
  template <class T>
  bool operator()(const T* aa, const T* t, T* r) const {
    const T w[3] = {T(world.x()), T(world.y()), T(world.z())};
    T p[3];
    ceres::AngleAxisRotatePoint(aa, w, p);
    p[0] += t[0] + T(shift);
    p[1] += t[1];
    p[2] += t[2];
    r[0] = T(fx) * p[0] / p[2] + T(cx) - T(observed.x());
    r[1] = T(fy) * p[1] / p[2] + T(cy) - T(observed.y());
    return true;
  }
};

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}

}  // namespace

TagDetector::TagDetector(const std::string& family) : family_(family) {
  det_ = apriltag_detector_create();
  apriltag_detector_add_family(det_, family_.get());
  det_->quad_decimate = 1;
  det_->refine_edges = true;
  det_->nthreads = 1;  // the caller parallelises over images
}

TagDetector::~TagDetector() { apriltag_detector_destroy(det_); }

std::vector<TagObservation> TagDetector::detect(const cv::Mat& gray) const {
  KP_REQUIRE(gray.type() == CV_8UC1 && gray.isContinuous(), "tag detection needs a continuous 8-bit grey image");
  image_u8_t im{gray.cols, gray.rows, static_cast<int32_t>(gray.step), const_cast<uint8_t*>(gray.data)};
  zarray_t* found = apriltag_detector_detect(det_, &im);
  std::vector<TagObservation> out;
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* d;
    zarray_get(found, i, &d);
    TagObservation t;
    t.id = d->id;
    for (int c = 0; c < 4; ++c) t.corners[static_cast<std::size_t>(c)] = {d->p[c][0] - 0.5, d->p[c][1] - 0.5};
    out.push_back(t);
  }
  apriltag_detections_destroy(found);
  return out;
}

CameraPose board_pose(const Board& b, const std::vector<TagObservation>& tags, const tod::CameraModel& cam,
                      double ransac_px) {
  CameraPose p;
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  correspondences(b, tags, obj, img);
  p.corners = static_cast<int>(obj.size());
  if (obj.size() < 8) return p;  // two tags or fewer: no reliable pose
  const cv::Mat k = camera_matrix(cam);
  auto errors = [&](const cv::Mat& rvec, const cv::Mat& tvec) {
    std::vector<cv::Point2d> proj;
    cv::projectPoints(obj, rvec, tvec, k, cv::noArray(), proj);
    std::vector<double> e;
    for (std::size_t i = 0; i < proj.size(); ++i) e.push_back(cv::norm(proj[i] - img[i]));
    return e;
  };
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  if (ransac_px <= 0) {  // trusted corners (simulation): every corner, no RANSAC
    if (!cv::solvePnP(obj, img, k, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_SQPNP)) return p;
    for (std::size_t i = 0; i < obj.size(); ++i) inliers.push_back(static_cast<int>(i));
  } else {
    // RANSAC over tags (OpenCV's point RANSAC degenerates on a planar board): each tag's four
    // corners give a pose by IPPE; the pose that the most corners agree with wins.
    std::size_t best = 0;
    for (std::size_t t = 0; t + 3 < obj.size(); t += 4) {
      const std::vector<cv::Point3d> o4(obj.begin() + static_cast<std::ptrdiff_t>(t),
                                        obj.begin() + static_cast<std::ptrdiff_t>(t + 4));
      const std::vector<cv::Point2d> i4(img.begin() + static_cast<std::ptrdiff_t>(t),
                                        img.begin() + static_cast<std::ptrdiff_t>(t + 4));
      cv::Mat r, tv;
      if (!cv::solvePnP(o4, i4, k, cv::noArray(), r, tv, false, cv::SOLVEPNP_IPPE)) continue;
      std::vector<int> in;
      const auto e = errors(r, tv);
      for (std::size_t i = 0; i < e.size(); ++i)
        if (e[i] < ransac_px * 4) in.push_back(static_cast<int>(i));  // loose: one tag's pose is less exact
      if (in.size() > best) {
        best = in.size();
        inliers = in;
        rvec = r;
        tvec = tv;
      }
    }
    if (inliers.size() < 8) return p;
    // Re-estimate on the consensus, then keep the corners within ransac_px of that pose.
    std::vector<cv::Point3d> oi;
    std::vector<cv::Point2d> ii;
    for (int i : inliers) {
      oi.push_back(obj[static_cast<std::size_t>(i)]);
      ii.push_back(img[static_cast<std::size_t>(i)]);
    }
    cv::solvePnP(oi, ii, k, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
    inliers.clear();
    const auto e = errors(rvec, tvec);
    for (std::size_t i = 0; i < e.size(); ++i)
      if (e[i] < ransac_px) inliers.push_back(static_cast<int>(i));
    if (inliers.size() < 6) return p;
  }
  std::vector<cv::Point3d> oi;
  std::vector<cv::Point2d> ii;
  for (int i : inliers) {
    oi.push_back(obj[static_cast<std::size_t>(i)]);
    ii.push_back(img[static_cast<std::size_t>(i)]);
  }
  cv::solvePnPRefineLM(oi, ii, k, cv::noArray(), rvec, tvec);
  std::vector<cv::Point2d> proj;
  cv::projectPoints(oi, rvec, tvec, k, cv::noArray(), proj);
  double sq = 0;
  for (std::size_t i = 0; i < proj.size(); ++i) sq += std::pow(cv::norm(proj[i] - ii[i]), 2);
  p.ok = true;
  p.world_to_camera = pose_from(rvec, tvec);
  p.inliers = static_cast<int>(inliers.size());
  p.rmse_px = std::sqrt(sq / static_cast<double>(proj.size()));
  return p;
}

double refine_stereo(const Board& b, const std::vector<TagObservation>& left, const std::vector<TagObservation>& right,
                     const tod::CameraModel& cam, Eigen::Matrix4d& w2l) {
  const Eigen::AngleAxisd start(Eigen::Matrix3d(w2l.topLeftCorner<3, 3>()));
  double aa[3] = {start.angle() * start.axis().x(), start.angle() * start.axis().y(), start.angle() * start.axis().z()};
  double t[3] = {w2l(0, 3), w2l(1, 3), w2l(2, 3)};
  ceres::Problem problem;
  std::vector<CornerResidual> all;
  for (int side = 0; side < 2; ++side) {
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    correspondences(b, side ? right : left, obj, img);
    for (std::size_t i = 0; i < obj.size(); ++i) {
      CornerResidual c{{obj[i].x, obj[i].y, obj[i].z}, {img[i].x, img[i].y}, cam.fx, cam.fy, cam.cx, cam.cy,
                       side ? -cam.baseline : 0.0};
      all.push_back(c);
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<CornerResidual, 2, 3, 3>(new CornerResidual(c)),
                               new ceres::HuberLoss(2.0), aa, t);
    }
  }
  ceres::Solver::Options opt;
  opt.linear_solver_type = ceres::DENSE_QR;
  opt.max_num_iterations = 50;
  ceres::Solver::Summary summary;
  ceres::Solve(opt, &problem, &summary);
  const Eigen::Vector3d axis(aa[0], aa[1], aa[2]);
  w2l.topLeftCorner<3, 3>() = axis.norm() > 0 ? Eigen::AngleAxisd(axis.norm(), axis.normalized()).toRotationMatrix()
                                              : Eigen::Matrix3d::Identity();
  w2l.topRightCorner<3, 1>() = Eigen::Vector3d(t[0], t[1], t[2]);
  double sq = 0;
  for (const auto& c : all) {
    double res[2];
    c(aa, t, res);
    sq += res[0] * res[0] + res[1] * res[1];
  }
  return all.empty() ? 0 : std::sqrt(sq / static_cast<double>(all.size()));
}

int DetectReport::posed() const {
  int n = 0;
  for (const auto& f : frames) n += f.ok;
  return n;
}

const FramePoses* DetectReport::find(const std::string& id) const {
  for (const auto& f : frames)
    if (f.id == id) return &f;
  return nullptr;
}

// A board printed at another scale than its file says poses every camera at a scaled distance,
// which no single view can see; a stereo pair can: its two cameras, posed independently from the
// tags, lie the calibrated baseline apart only at the right scale. The median ratio over the
// frames where both images see enough tags, if 3 or more do.
std::optional<double> stereo_scale(const DetectReport& r, const tod::CameraModel& camera, int min_tags) {
  std::vector<double> ratios;
  for (const auto& f : r.frames)
    if (f.ok && f.right.ok && static_cast<int>(f.right_tags.size()) >= min_tags)
      ratios.push_back((camera_centre(f.left.world_to_camera) - camera_centre(f.right.world_to_camera)).norm() /
                       camera.baseline);
  if (ratios.size() < 3) return std::nullopt;
  std::nth_element(ratios.begin(), ratios.begin() + static_cast<std::ptrdiff_t>(ratios.size() / 2), ratios.end());
  return ratios[ratios.size() / 2];
}

DetectReport detect_scan(const ScanInput& scan, const Board& board, const DetectOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  DetectReport r;
  r.frames.resize(scan.frames.size());
  std::mutex tags_mutex;
  std::set<int> seen_ids;
  auto keep_board_tags = [&](std::vector<TagObservation> all) {
    std::vector<TagObservation> kept;
    std::lock_guard lock(tags_mutex);
    for (auto& t : all) {
      seen_ids.insert(t.id);
      if (board.find(t.id)) kept.push_back(t);
    }
    return kept;
  };
  // libapriltag's detector is not safe to share: a frame borrows one no other frame is using
  // (at most one per worker), and all are freed with the scan (a detector holds tens of MB).
  std::mutex detectors_mutex;
  std::vector<std::unique_ptr<TagDetector>> idle_detectors;
  auto borrow_detector = [&] {
    std::lock_guard lock(detectors_mutex);
    if (idle_detectors.empty()) return std::make_unique<TagDetector>(board.family);
    auto d = std::move(idle_detectors.back());
    idle_detectors.pop_back();
    return d;
  };
  auto frame = [&](std::size_t i) {
    std::unique_ptr<TagDetector> det = borrow_detector();
    const ScanFrame& sf = scan.frames[i];
    FramePoses& f = r.frames[i];
    f.id = sf.id;
    for (int side = 0; side < 2; ++side) {
      const fs::path& path = side ? sf.right : sf.left;
      const cv::Mat gray = read_image(path, ImageMode::gray, side ? "the right image" : "the left image");
      KP_REQUIRE(gray.cols == scan.camera.resx && gray.rows == scan.camera.resy, path.string(), ": ", gray.cols, "x",
                 gray.rows, " differs from data_params.pbtxt's ", scan.camera.resx, "x", scan.camera.resy,
                 "; both images of every frame must have the camera's size (a crop or a resize of one of them?)");
      (side ? f.right_tags : f.left_tags) = keep_board_tags(det->detect(gray));
    }
    {
      std::lock_guard lock(detectors_mutex);
      idle_detectors.push_back(std::move(det));
    }
    f.left = board_pose(board, f.left_tags, scan.camera, o.ransac_px);
    tod::CameraModel right_cam = scan.camera;
    f.right = board_pose(board, f.right_tags, right_cam, o.ransac_px);
    if (static_cast<int>(f.left_tags.size()) < o.min_tags) {
      f.rejected = detail::concat(f.left_tags.size(), " board tag(s) in the left image, fewer than ", o.min_tags);
    } else if (!f.left.ok) {
      f.rejected = "PnP found no consistent pose for the left image";
    } else {
      f.ok = true;
      f.world_to_left = f.left.world_to_camera;
      f.rmse_px = f.left.rmse_px;
      if (o.stereo && f.right_tags.size() >= 2)
        f.rmse_px = refine_stereo(board, f.left_tags, f.right_tags, scan.camera, f.world_to_left);
    }
  };
  parallel_for(scan.frames.size(), o.threads, frame, [&](std::size_t done, std::size_t total) {
    if (o.progress) o.progress(static_cast<int>(done), static_cast<int>(total));
  });
  bool any = false;
  for (const auto& f : r.frames) any = any || !f.left_tags.empty() || !f.right_tags.empty();
  if (!any) {
    auto append = [](std::string& list, int id) {
      if (!list.empty()) list += ' ';
      list += std::to_string(id);
    };
    std::string ids, board_ids;
    for (int id : seen_ids) append(ids, id);
    for (const auto& t : board.tags) append(board_ids, t.id);
    throw Error(detail::concat(
        "none of the board's ", board.family, " tags (ids ", board_ids, ") was found in any of the ",
        scan.frames.size(), " frames",
        ids.empty() ? std::string("; no tag of that family was detected at all") : "; the images show ids " + ids,
        " — wrong board file?"));
  }
  if (r.posed() == 0) {
    std::size_t most = 0, enough = 0;
    std::string where;
    for (const auto& f : r.frames) {
      if (f.left_tags.size() > most || where.empty()) {
        most = std::max(most, f.left_tags.size());
        where = f.id;
      }
      enough += static_cast<int>(f.left_tags.size()) >= o.min_tags;
    }
    if (enough > 0)  // the tags are there, but no board pose fits their corners
      throw Error(detail::concat(
          scan.dir.string(), ": no frame could be posed, though ", enough, " of the ", scan.frames.size(),
          " frames show ", o.min_tags, " or more board tags (up to ", most, ", frame ", where,
          "): no single board pose fits their corners, so the board file does not match the print. Measure a "
          "printed tag's outer black square against tag_size and the distances between tag centres against the "
          "tags' center values; if the whole print is scaled, multiply every length in the board file (tag_size, "
          "board_size, texture_region, each center) by the same factor"));
    throw Error(detail::concat(scan.dir.string(), ": no frame could be posed: every one of the ", scan.frames.size(),
                               " frames shows fewer than ", o.min_tags,
                               " board tags in its left image (the most: ", most, ", frame ", where,
                               "); film the scan with ", o.min_tags, " or more of the board's tags in view"));
  }
  r.stereo_scale = stereo_scale(r, scan.camera, o.min_tags);
  if (r.stereo_scale && std::abs(*r.stereo_scale - 1.0) > kMaxStereoScaleError) {
    char numbers[640];
    std::snprintf(numbers, sizeof numbers,
                  "%.2f times those of the printed board (posed from the tags, the two cameras are %.3f m apart; "
                  "data_params.pbtxt's baseline is %.3f m; at most %.0f %% off is accepted). If the board was printed "
                  "scaled (a printer's \"fit to page\"), multiply every length in the board file (tag_size, "
                  "board_size, texture_region and each tag's center) by %.2f, or print it again at 100 %%; if the "
                  "board file is right, the baseline is wrong",
                  *r.stereo_scale, *r.stereo_scale * scan.camera.baseline, scan.camera.baseline,
                  100 * kMaxStereoScaleError, 1.0 / *r.stereo_scale);
    throw Error(detail::concat(scan.dir.string(), ": the board file's sizes look ", numbers));
  }
  std::vector<double> rm;
  for (const auto& f : r.frames)
    if (f.ok) rm.push_back(f.rmse_px);
  r.rmse_mean = mean(rm);
  double var = 0;
  for (double x : rm) var += (x - r.rmse_mean) * (x - r.rmse_mean);
  r.rmse_std = rm.size() > 1 ? std::sqrt(var / static_cast<double>(rm.size() - 1)) : 0;
  if (r.rmse_mean > kMaxCornerRmsePx) {
    char numbers[200];
    std::snprintf(numbers, sizeof numbers, "%.2f px on average over %zu posed frames (at most %.1f px is accepted)",
                  r.rmse_mean, rm.size(), kMaxCornerRmsePx);
    throw Error(detail::concat(
        scan.dir.string(), ": the tag corners fit the board poses to ", numbers,
        ": the board file does not match the print (check tag_size against a printed tag's outer black square and "
        "the tags' center values against the print), or the images are badly blurred"));
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

nlohmann::json report_json(const DetectReport& r, const ScanInput& scan) {
  auto flat = [](const Eigen::Matrix4d& m) {
    std::vector<double> v;
    for (int i = 0; i < 16; ++i) v.push_back(m(i / 4, i % 4));
    return v;
  };
  auto tags = [](const std::vector<TagObservation>& ts) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& t : ts) {
      nlohmann::json c = nlohmann::json::array();
      for (const auto& p : t.corners) c.push_back({p.x(), p.y()});
      a.push_back({{"id", t.id}, {"corners", c}});
    }
    return a;
  };
  nlohmann::json j{{"step", "detect"},
                   {"scan", scan.dir.string()},
                   {"camera",
                    {{"fx", scan.camera.fx},
                     {"fy", scan.camera.fy},
                     {"cx", scan.camera.cx},
                     {"cy", scan.camera.cy},
                     {"baseline", scan.camera.baseline},
                     {"resx", scan.camera.resx},
                     {"resy", scan.camera.resy}}},
                   {"rmse_definition",
                    "root mean square 2D distance (px) between detected tag corners and the board's "
                    "corners projected with the frame's pose"},
                   {"frames", nlohmann::json::array()}};
  std::vector<std::string> rejected;
  for (const auto& f : r.frames) {
    nlohmann::json e{{"id", f.id},
                     {"posed", f.ok},
                     {"tags_left", tags(f.left_tags)},
                     {"tags_right", tags(f.right_tags)},
                     {"rmse_left_px", f.left.rmse_px},
                     {"rmse_right_px", f.right.rmse_px}};
    if (f.ok) {
      e["world_to_left"] = flat(f.world_to_left);
      e["rmse_px"] = f.rmse_px;
    } else {
      e["rejected"] = f.rejected;
      rejected.push_back(f.id);
    }
    j["frames"].push_back(e);
  }
  j["summary"] = {{"frames", r.frames.size()},
                  {"posed", r.posed()},
                  {"rejected", rejected},
                  {"rmse_mean_px", r.rmse_mean},
                  {"rmse_std_px", r.rmse_std},
                  {"stereo_scale", r.stereo_scale ? nlohmann::json(*r.stereo_scale) : nlohmann::json()},
                  {"seconds", r.seconds},
                  {"frames_per_s", r.seconds > 0 ? r.frames.size() / r.seconds : 0}};
  return j;
}

DetectReport report_from_json(const nlohmann::json& j, const std::string& where) {
  DetectReport r;
  try {
    KP_REQUIRE(j.at("step") == "detect", where, ": not a detect report");
    auto tags = [&where](const nlohmann::json& a) {
      std::vector<TagObservation> ts;
      for (const auto& t : a) {
        TagObservation o;
        o.id = static_cast<int>(json_int(t, "id", where, 0, 1 << 20));
        for (int c = 0; c < 4; ++c)
          o.corners[static_cast<std::size_t>(c)] =
              Eigen::Vector2d(t.at("corners").at(c).at(0).get<double>(), t.at("corners").at(c).at(1).get<double>());
        ts.push_back(o);
      }
      return ts;
    };
    for (const auto& e : j.at("frames")) {
      FramePoses f;
      f.id = e.at("id");
      f.ok = e.at("posed");
      f.left_tags = tags(e.at("tags_left"));
      f.right_tags = tags(e.at("tags_right"));
      if (f.ok) {
        const auto m = e.at("world_to_left").get<std::vector<double>>();
        KP_REQUIRE(m.size() == 16, where, ": frame ", f.id, ": world_to_left has ", m.size(),
                   " numbers, a 4x4 transform needs 16");
        for (std::size_t i = 0; i < 16; ++i) f.world_to_left(static_cast<int>(i / 4), static_cast<int>(i % 4)) = m[i];
        f.rmse_px = e.at("rmse_px");
      } else {
        f.rejected = e.value("rejected", "");
      }
      r.frames.push_back(f);
    }
    r.rmse_mean = j.at("summary").at("rmse_mean_px");
    r.rmse_std = j.at("summary").at("rmse_std_px");
    if (const auto& sc = j.at("summary").value("stereo_scale", nlohmann::json()); sc.is_number())
      r.stereo_scale = sc.get<double>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(detail::concat(where, ": malformed detect report (", e.what(), ")"));
  }
  return r;
}

}  // namespace kp::label
