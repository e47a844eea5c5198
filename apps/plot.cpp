#include "apps/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

namespace kp::app {

int height_below_frame(int n) { return 52 + 18 * n; }

std::string tick_label(double v) {
  char b[32];
  std::snprintf(b, sizeof b, std::abs(v) >= 100 || v == std::round(v) ? "%.0f" : std::abs(v) >= 1 ? "%.1f" : "%.3g", v);
  return b;
}

std::vector<double> nice_ticks(double lo, double hi, int count, bool log_scale) {
  std::vector<double> t;
  if (!(hi > lo) || count < 1) return {lo};
  if (log_scale) {
    const int a = static_cast<int>(std::floor(std::log10(lo))), b = static_cast<int>(std::ceil(std::log10(hi)));
    const bool dense = b - a <= 2;  // few decades: 1, 2, 5 in each
    for (int e = a; e <= b; ++e)
      for (double m : dense ? std::vector<double>{1, 2, 5} : std::vector<double>{1}) {
        const double v = m * std::pow(10.0, e);
        if (v >= lo * (1 - 1e-9) && v <= hi * (1 + 1e-9)) t.push_back(v);
      }
    return t;
  }
  const double raw = (hi - lo) / count, mag = std::pow(10.0, std::floor(std::log10(raw))), f = raw / mag;
  const double step = (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * mag;
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step)
    t.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  return t;
}

namespace {

void text(cv::Mat& img, const std::string& s, cv::Point at, double size) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, size, {0, 0, 0}, 1, cv::LINE_AA);
}

int text_width(const std::string& s, double size) {
  int base = 0;
  return cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, size, 1, &base).width;
}

bool drawable(const cv::Point2d& p, bool log_y) {
  return std::isfinite(p.x) && std::isfinite(p.y) && (!log_y || p.y > 0);
}

}  // namespace

void draw_panel(cv::Mat& img, const Panel& p, const std::vector<Series>& series, const std::vector<Series>& levels) {
  const cv::Rect& r = p.frame;
  double lo = p.y_min, hi = p.y_max;
  if (!p.fixed_y) {
    lo = 1e300;
    hi = -1e300;
    for (const auto* group : {&series, &levels})
      for (const auto& s : *group)
        for (const auto& q : s.points)
          if (drawable(q, p.log_y)) {
            lo = std::min(lo, q.y);
            hi = std::max(hi, q.y);
          }
    if (lo > hi) return;  // nothing to draw
    if (!p.log_y) lo = std::min(lo, 0.0);
    if (hi <= lo) hi = lo + 1;
  }
  auto fy = [&](double v) { return p.log_y ? std::log10(std::max(v, 1e-12)) : v; };
  const double a = fy(lo), b = fy(hi) + (p.fixed_y ? 0.0 : p.log_y ? 0.05 : 0.05 * (hi - lo));
  const double xspan = std::max(p.x_max - p.x_min, 1e-12);
  auto px = [&](double x, double v) {
    return cv::Point(r.x + static_cast<int>(std::lround((x - p.x_min) / xspan * r.width)),
                     r.y + r.height - static_cast<int>(std::lround((fy(v) - a) / (b - a) * r.height)));
  };
  auto unfy = [&](double t) { return p.log_y ? std::pow(10.0, t) : t; };
  const cv::Scalar grid(232, 232, 232);
  for (double v : nice_ticks(unfy(a), unfy(b), p.y_ticks, p.log_y)) {
    const cv::Point q = px(p.x_min, v);
    cv::line(img, q, {r.x + r.width, q.y}, grid, 1);
    const std::string s = tick_label(v);
    text(img, s, q + cv::Point(-8 - text_width(s, 0.4), 4), 0.4);
  }
  for (double x : nice_ticks(p.x_min, p.x_max, p.x_ticks)) {
    const cv::Point q = px(x, unfy(a));
    cv::line(img, q, {q.x, r.y}, grid, 1);
    const std::string s = tick_label(x);
    // Centred under the tick, but kept inside the image (the last label at the right edge).
    const int w = text_width(s, 0.4), x0 = std::min(q.x - w / 2, img.cols - w - 2);
    text(img, s, {x0, q.y + 17}, 0.4);
  }
  cv::rectangle(img, r, {0, 0, 0}, 1);
  text(img, p.title, {r.x, r.y - 10}, 0.52);
  if (!p.x_label.empty())
    text(img, p.x_label, {r.x + r.width / 2 - text_width(p.x_label, 0.5) / 2, r.y + r.height + 40}, 0.5);
  if (std::isfinite(p.mark_x)) {
    const int x = px(p.mark_x, unfy(a)).x;
    for (int y = r.y; y < r.y + r.height; y += 8)
      cv::line(img, {x, y}, {x, std::min(y + 4, r.y + r.height)}, {0, 150, 0}, 1);
  }
  cv::Mat roi = img(r & cv::Rect(0, 0, img.cols, img.rows));
  const cv::Point origin = r.tl();
  for (const auto& l : levels)
    for (const auto& q : l.points) {
      if (!drawable(q, p.log_y)) continue;
      const int y = px(p.x_min, q.y).y - origin.y;
      cv::line(roi, {0, y}, {r.width, y}, l.colour, l.thickness, cv::LINE_AA);
    }
  for (const auto& s : series) {
    std::vector<cv::Point> pts;
    for (const auto& q : s.points)
      if (drawable(q, p.log_y)) pts.push_back(px(q.x, q.y) - origin);
    if (pts.size() == 1) cv::circle(roi, pts[0], 3, s.colour, cv::FILLED, cv::LINE_AA);
    cv::polylines(roi, pts, false, s.colour, s.thickness, cv::LINE_AA);
  }
  std::vector<const Series*> legend;
  int widest = 0;
  for (const auto* group : {&series, &levels})
    for (const auto& s : *group)
      if (!s.label.empty()) {
        legend.push_back(&s);
        widest = std::max(widest, text_width(s.label, 0.4));
      }
  const int rows = static_cast<int>(legend.size());
  if (rows == 0) return;
  // The legend box at one corner of the frame, and how many sampled curve pixels it would cover.
  using L = Panel::Legend;
  auto box_at = [&](L where) {
    const bool left = where == L::top_left || where == L::bottom_left,
               bottom = where == L::bottom_right || where == L::bottom_left;
    const int x = left ? r.x + 10 : r.x + r.width - widest - 38, h = 18 * rows + 4;
    return cv::Rect(x, bottom ? r.y + r.height - h - 8 : r.y + 3, widest + 34, h);
  };
  L where = p.legend;
  if (where == L::clearest) {
    std::size_t fewest = SIZE_MAX;
    for (L c : {L::top_right, L::top_left, L::bottom_right, L::bottom_left}) {
      const cv::Rect b = box_at(c);
      std::size_t covered = 0;
      for (const auto& s : series) {
        std::vector<cv::Point> pts;
        for (const auto& q : s.points)
          if (drawable(q, p.log_y)) pts.push_back(px(q.x, q.y));
        for (std::size_t i = 0; i + 1 < pts.size(); ++i)
          for (int t = 0; t <= 8; ++t) covered += b.contains(pts[i] + (pts[i + 1] - pts[i]) * t / 8);
        if (pts.size() == 1) covered += b.contains(pts[0]);
      }
      for (const auto& l : levels)
        for (const auto& q : l.points)
          if (drawable(q, p.log_y)) covered += 9 * (px(p.x_min, q.y).y >= b.y && px(p.x_min, q.y).y < b.y + b.height);
      if (covered < fewest) {
        fewest = covered;
        where = c;
      }
    }
  }
  for (int i = 0; i < rows; ++i) {
    cv::Point at;
    if (where == L::below) {
      at = cv::Point(r.x + 14, r.y + r.height + height_below_frame(i + 1) - 6);
    } else {
      const cv::Rect b = box_at(where);
      at = cv::Point(b.x + 4, b.y + 15 + 18 * i);
    }
    cv::rectangle(img, at + cv::Point(-4, -13), at + cv::Point(widest + 30, 5), {255, 255, 255}, cv::FILLED);
    cv::line(img, at + cv::Point(0, -4), at + cv::Point(18, -4), legend[static_cast<std::size_t>(i)]->colour, 2,
             cv::LINE_AA);
    text(img, legend[static_cast<std::size_t>(i)]->label, at + cv::Point(24, 0), 0.4);
  }
}

}  // namespace kp::app
