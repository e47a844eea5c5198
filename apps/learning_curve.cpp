#include "apps/learning_curve.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "keypose/data/tod_io.h"

namespace kp::app {

namespace {

struct Series {
  std::vector<cv::Point2d> points;  // (step, value)
  cv::Scalar colour;
  std::string label;
  int thickness = 2;
};

std::string number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, std::abs(v) >= 100 || v == std::round(v) ? "%.0f" : std::abs(v) >= 1 ? "%.1f" : "%.3g", v);
  return b;
}

// One panel: axes with ticks, the series as polylines, a horizontal line per `levels` entry, and
// a vertical marker at `mark_step` (if >= 0). log_y for losses.
void panel(cv::Mat& img, cv::Rect r, const std::string& title, const std::vector<Series>& series,
           const std::vector<Series>& levels, double max_step, double mark_step, bool log_y) {
  double lo = 1e300, hi = -1e300;
  for (const auto* group : {&series, &levels})
    for (const auto& s : *group)
      for (const auto& p : s.points)
        if (std::isfinite(p.y) && (!log_y || p.y > 0)) {
          lo = std::min(lo, p.y);
          hi = std::max(hi, p.y);
        }
  if (lo > hi) return;
  if (!log_y) lo = std::min(lo, 0.0);
  if (hi <= lo) hi = lo + 1;
  auto fy = [&](double v) { return log_y ? std::log10(std::max(v, 1e-12)) : v; };
  const double a = fy(lo), b = fy(hi) + (log_y ? 0.05 : 0.05 * (hi - lo));
  auto px = [&](double step, double v) {
    return cv::Point(r.x + static_cast<int>(step / std::max(1.0, max_step) * r.width),
                     r.y + r.height - static_cast<int>((fy(v) - a) / (b - a) * r.height));
  };
  const cv::Scalar grid(232, 232, 232), black(0, 0, 0);
  for (int i = 0; i <= 5; ++i) {
    const double v = log_y ? std::pow(10.0, a + (b - a) * i / 5) : a + (b - a) * i / 5;
    const cv::Point p = px(0, v);
    cv::line(img, p, {r.x + r.width, p.y}, grid, 1);
    cv::putText(img, number(v), p + cv::Point(-52, 4), cv::FONT_HERSHEY_SIMPLEX, 0.38, black, 1, cv::LINE_AA);
    const double step = max_step * i / 5;
    const cv::Point q = px(step, log_y ? std::pow(10.0, a) : a);
    cv::line(img, q, {q.x, r.y}, grid, 1);
    cv::putText(img, number(step), q + cv::Point(-10, 16), cv::FONT_HERSHEY_SIMPLEX, 0.38, black, 1, cv::LINE_AA);
  }
  cv::rectangle(img, r, black, 1);
  cv::putText(img, title, {r.x, r.y - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1, cv::LINE_AA);
  if (mark_step >= 0) {
    const int x = px(mark_step, 1).x;
    for (int y = r.y; y < r.y + r.height; y += 8) cv::line(img, {x, y}, {x, std::min(y + 4, r.y + r.height)}, {0, 150, 0}, 1);
  }
  cv::Mat roi = img(r);
  auto local = [&](const cv::Point& p) { return p - r.tl(); };
  for (const auto& l : levels)
    for (const auto& p : l.points) {
      const int y = local(px(0, p.y)).y;
      cv::line(roi, {0, y}, {r.width, y}, l.colour, l.thickness, cv::LINE_AA);
    }
  for (const auto& s : series) {
    std::vector<cv::Point> pts;
    for (const auto& p : s.points)
      if (std::isfinite(p.y) && (!log_y || p.y > 0)) pts.push_back(local(px(p.x, p.y)));
    if (pts.size() == 1) cv::circle(roi, pts[0], 3, s.colour, cv::FILLED, cv::LINE_AA);
    cv::polylines(roi, pts, false, s.colour, s.thickness, cv::LINE_AA);
  }
  int row = 0, widest = 0;
  for (const auto* group : {&series, &levels})
    for (const auto& s : *group) {
      int base = 0;
      widest = std::max(widest, cv::getTextSize(s.label, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, &base).width);
    }
  for (const auto* group : {&series, &levels})
    for (const auto& s : *group) {
      if (s.label.empty()) continue;
      const cv::Point at(r.x + r.width - widest - 34, r.y + 16 + 16 * row++);
      cv::rectangle(img, at + cv::Point(-4, -12), at + cv::Point(widest + 28, 5), cv::Scalar(255, 255, 255), cv::FILLED);
      cv::line(img, at + cv::Point(0, -4), at + cv::Point(18, -4), s.colour, 2, cv::LINE_AA);
      cv::putText(img, s.label, at + cv::Point(24, 0), cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1, cv::LINE_AA);
    }
}

}  // namespace

bool plot_learning_curve(const std::filesystem::path& log, const std::filesystem::path& png) {
  std::ifstream in(log);
  if (!in) return false;
  Series loss{{}, {200, 80, 0}, "training loss"};
  Series mae{{}, {0, 0, 0}, "validation"}, uv{{}, {200, 80, 0}, "UV (validation)"}, disp{{}, {0, 120, 230}, "disparity (validation)"};
  Series base_mae{{}, {160, 160, 160}, "predict-the-mean", 1}, base_uv{{}, {230, 180, 140}, "UV, mean", 1},
      base_disp{{}, {140, 190, 240}, "disparity, mean", 1};
  double max_step = 1, best_step = -1, best = 1e300;
  std::string line;
  while (std::getline(in, line)) {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const nlohmann::json::exception&) {
      continue;  // a line cut by an interrupted run
    }
    const double step = j.value("step", 0.0);
    max_step = std::max(max_step, step);
    if (j.contains("loss")) loss.points.emplace_back(step, j["loss"].get<double>());
    for (auto [key, m, u, d] : {std::tuple{"validation", &mae, &uv, &disp}, std::tuple{"baseline", &base_mae, &base_uv, &base_disp}}) {
      if (!j.contains(key)) continue;
      const auto& o = j[key]["overall"];
      const double v = o.value("mae_mm", NAN);
      m->points.emplace_back(step, v);
      u->points.emplace_back(step, o.value("uv_mae_px", NAN));
      d->points.emplace_back(step, o.value("disparity_mae_px", NAN));
      if (std::string(key) == "validation" && v < best) {
        best = v;
        best_step = step;
      }
    }
  }
  if (loss.points.empty() && mae.points.empty()) return false;
  const int w = 900, ph = 230, left = 70, gap = 60;
  const int panels = mae.points.empty() ? 1 : 3;
  cv::Mat img(40 + panels * (ph + gap), w, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Rect r0(left, 40, w - left - 20, ph);
  panel(img, r0, "training loss (log scale) against step", {loss}, {}, max_step, best_step, true);
  if (panels == 3) {
    mae.label = best_step >= 0 ? "validation (best " + number(best) + " mm at " + number(best_step) + ")" : "validation";
    panel(img, r0 + cv::Point(0, ph + gap), "validation 3D MAE (mm); dashes: the best checkpoint", {mae}, {base_mae}, max_step,
          best_step, false);
    panel(img, r0 + cv::Point(0, 2 * (ph + gap)), "validation image (UV) and disparity error (px)", {uv, disp},
          {base_uv, base_disp}, max_step, best_step, false);
  }
  cv::putText(img, "step", {w / 2, img.rows - 14}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  tod::write_image(png, img);
  return true;
}

}  // namespace kp::app
