#include "apps/error_curve_plot.h"

#include <algorithm>
#include <cstdio>
#include <iterator>
#include <opencv2/imgproc.hpp>

#include "apps/plot.h"
#include "core/order_statistics.h"
#include "keypose/data/tod_io.h"

namespace kp::app {

namespace {

// Fraction of keypoints under each error from 0 to 10 cm, x in cm.
std::vector<cv::Point2d> cumulative(std::vector<double> e, int samples) {
  std::sort(e.begin(), e.end());
  std::vector<cv::Point2d> pts;
  for (int i = 0; i <= samples; ++i) {
    const double t = kAucRangeMm * i / samples;
    const auto under = static_cast<double>(std::upper_bound(e.begin(), e.end(), t) - e.begin());
    pts.emplace_back(t / 10.0, e.empty() ? 0.0 : under / static_cast<double>(e.size()));
  }
  return pts;
}

std::vector<cv::Point2d> cumulative(const std::vector<KeypointResult>& ks, int samples) {
  std::vector<double> e;
  for (const auto& k : ks) e.push_back(k.error_mm);
  return cumulative(std::move(e), samples);
}

const cv::Scalar kColours[] = {{200, 80, 0},  {0, 140, 255}, {40, 160, 40}, {0, 0, 200},
                               {160, 0, 160}, {120, 120, 0}, {0, 0, 0},     {0, 200, 200}};

// The axes both pictures share; the legend below the frame, `rows` of it.
cv::Mat curve_canvas(int rows, Panel& p) {
  p.frame = cv::Rect(70, 40, 630, 380);
  p.x_label = "3D keypoint error (cm)";
  p.x_max = kAucRangeMm / 10.0;
  p.x_ticks = p.y_ticks = 10;
  p.fixed_y = true;
  p.legend = Panel::Legend::below;  // a good model's curve fills the top left, the baseline's the bottom right
  return cv::Mat(p.frame.y + p.frame.height + height_below_frame(rows) + 8, 720, CV_8UC3, cv::Scalar(255, 255, 255));
}

std::string legend(const std::string& name, const MetricSummary& m) {
  char text[160];
  std::snprintf(text, sizeof text, "%s: MAE %.1f mm, <2cm %.0f%%, AUC %.3f", name.c_str(), m.mae_mm, 100 * m.under_2cm,
                m.auc_10cm);
  return text;
}

}  // namespace

void plot_error_curves(const EvalReport& r, const std::filesystem::path& png, const EvalReport* baseline) {
  const int rows = (r.objects.size() > 1 ? static_cast<int>(r.objects.size()) : 0) + (baseline ? 2 : 1);
  Panel p;
  cv::Mat img = curve_canvas(rows, p);
  p.title = "fraction of keypoints under the error";
  const int samples = p.frame.width;
  std::vector<Series> curves;
  if (r.objects.size() > 1) {
    int ci = 0;
    for (const auto& [o, m] : r.objects) {
      std::vector<KeypointResult> ks;
      for (const auto& k : r.keypoints)
        if (object_of(k.source) == o) ks.push_back(k);
      curves.push_back({cumulative(ks, samples), kColours[(ci++) % 6], legend(o, m), 1});
    }
  }
  if (baseline)
    curves.push_back(
        {cumulative(baseline->keypoints, samples), {150, 150, 150}, legend("mean baseline", baseline->overall)});
  curves.push_back({cumulative(r.keypoints, samples), {0, 0, 0}, legend(baseline ? "model, all" : "all", r.overall)});
  draw_panel(img, p, curves);
  tod::write_image(png, img);
}

void plot_compared_error_curves(const std::vector<NamedErrors>& named, const std::string& title,
                                const std::filesystem::path& png, const NamedErrors* baseline) {
  Panel p;
  cv::Mat img = curve_canvas(static_cast<int>(named.size()) + (baseline ? 1 : 0), p);
  p.title = title;
  std::vector<Series> curves;
  const auto add = [&](const NamedErrors& n, const cv::Scalar& colour) {
    double mae = 0;
    for (double x : n.errors_mm) mae += x / static_cast<double>(n.errors_mm.size());
    char text[160];
    if (n.errors_mm.empty())
      std::snprintf(text, sizeof text, "%s: no keypoint scored", n.name.c_str());
    else
      std::snprintf(text, sizeof text, "%s: MAE %.1f mm, 90th pct %.1f mm", n.name.c_str(), mae,
                    quantile(n.errors_mm, 0.9));
    curves.push_back({cumulative(n.errors_mm, p.frame.width), colour, text});
  };
  if (baseline) add(*baseline, {150, 150, 150});
  for (std::size_t i = 0; i < named.size(); ++i) add(named[i], kColours[i % std::size(kColours)]);
  draw_panel(img, p, curves);
  tod::write_image(png, img);
}

}  // namespace kp::app
