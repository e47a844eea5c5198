#include "labeling/monte_carlo.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <random>

#include "core/error.h"
#include "core/geometry.h"
#include "core/parallel.h"
#include "labeling/detect.h"
#include "labeling/triangulate.h"

namespace kp::label {

McResult monte_carlo(const Board& board, const tod::CameraModel& cam, const std::vector<McView>& views,
                     const std::vector<Eigen::Vector3d>& keypoints, const McOptions& o) {
  KP_REQUIRE(views.size() >= 2, "mc: needs at least 2 views, got ", views.size());
  KP_REQUIRE(o.trials >= 1 && o.corner_rms_px >= 0 && o.click_rms_px >= 0, "mc: trials ", o.trials,
             " must be positive and the noise levels non-negative");
  const double sc = o.corner_rms_px, sk = o.click_rms_px;
  std::vector<std::vector<double>> per_trial(static_cast<std::size_t>(o.trials));
  std::atomic<int> failed{0};
  auto project = [&](const Eigen::Matrix4d& w2c, const Eigen::Vector3d& p) {
    return kp::project(cam, tod::apply(w2c, p));
  };
  auto trial = [&](std::size_t ti) {
    const int t = static_cast<int>(ti);
    std::mt19937_64 rng(o.seed * 1000003ull + static_cast<std::uint64_t>(t));
    std::normal_distribution<double> nc(0, sc), nk(0, sk);
    std::vector<Eigen::Matrix4d> est;
    bool ok = true;
    for (const auto& v : views) {
      std::vector<TagObservation> obs;
      for (int id : v.tag_ids) {
        const BoardTag* bt = board.find(id);
        if (!bt) continue;
        TagObservation ob;
        ob.id = id;
        const auto corners = board.corners(static_cast<std::size_t>(bt - board.tags.data()));
        for (int c = 0; c < 4; ++c)
          ob.corners[static_cast<std::size_t>(c)] =
              project(v.world_to_left, corners[static_cast<std::size_t>(c)]) + Eigen::Vector2d(nc(rng), nc(rng));
        obs.push_back(ob);
      }
      const CameraPose p = board_pose(board, obs, cam, 0);  // simulated corners have no outliers
      ok = ok && p.ok;
      est.push_back(p.world_to_camera);
    }
    if (!ok) {
      ++failed;
      return;
    }
    for (const auto& k : keypoints) {
      std::vector<Observation> obs;
      for (std::size_t i = 0; i < views.size(); ++i)
        obs.push_back({est[i], project(views[i].world_to_left, k) + Eigen::Vector2d(nk(rng), nk(rng))});
      per_trial[static_cast<std::size_t>(t)].push_back(1000 * (triangulate_point(obs, cam) - k).norm());
    }
  };
  parallel_for(static_cast<std::size_t>(o.trials), o.threads, trial, [&](std::size_t done, std::size_t total) {
    if (o.progress) o.progress(static_cast<int>(done), static_cast<int>(total));
  });
  McResult r;
  r.failed = failed;
  for (const auto& e : per_trial) r.errors_mm.insert(r.errors_mm.end(), e.begin(), e.end());
  KP_REQUIRE(!r.errors_mm.empty(), "mc: every trial failed to estimate a pose; do the views see 3 or more tags?");
  double sq = 0, s = 0;
  for (double e : r.errors_mm) {
    sq += e * e;
    s += e;
  }
  const double n = static_cast<double>(r.errors_mm.size());
  r.rmse_mm = std::sqrt(sq / n);
  r.mean_mm = s / n;
  std::vector<double> sorted = r.errors_mm;
  std::sort(sorted.begin(), sorted.end());
  auto pct = [&](double q) {
    return sorted[std::min(sorted.size() - 1, static_cast<std::size_t>(q * static_cast<double>(sorted.size())))];
  };
  r.p50 = pct(0.5);
  r.p90 = pct(0.9);
  r.p95 = pct(0.95);
  r.p99 = pct(0.99);
  r.max_mm = sorted.back();
  return r;
}

nlohmann::json report_json(const McResult& r, const McOptions& o, int views) {
  return {{"step", "mc"},
          {"trials", o.trials},
          {"views", views},
          {"corner_rms_px", o.corner_rms_px},
          {"click_rms_px", o.click_rms_px},
          {"noise_model", "Gaussian, sd = the given RMS on each pixel coordinate (u and v)"},
          {"rmse_mm", r.rmse_mm},
          {"mean_mm", r.mean_mm},
          {"percentiles_mm", {{"50", r.p50}, {"90", r.p90}, {"95", r.p95}, {"99", r.p99}, {"max", r.max_mm}}},
          {"failed_trials", r.failed}};
}

std::string histogram(const McResult& r, int bins) {
  const double top = r.p99 > 0 ? r.p99 : 1;
  std::vector<int> count(static_cast<std::size_t>(bins), 0);
  int over = 0;
  for (double e : r.errors_mm) {
    const int b = static_cast<int>(e / top * bins);
    if (b >= bins)
      ++over;
    else
      ++count[static_cast<std::size_t>(b)];
  }
  const int most = std::max(1, *std::max_element(count.begin(), count.end()));
  std::string s;
  char line[160];
  for (int b = 0; b < bins; ++b) {
    const int bar = count[static_cast<std::size_t>(b)] * 50 / most;
    std::snprintf(line, sizeof line, "  %5.2f-%5.2f mm %7d %s\n", top * b / bins, top * (b + 1) / bins,
                  count[static_cast<std::size_t>(b)], std::string(static_cast<std::size_t>(bar), '#').c_str());
    s += line;
  }
  std::snprintf(line, sizeof line, "  > %5.2f mm     %7d (the worst 1%%)\n", top, over);
  return s + line;
}

}  // namespace kp::label
