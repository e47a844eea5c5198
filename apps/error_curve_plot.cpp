#include "apps/error_curve_plot.h"

#include <algorithm>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "apps/plot.h"
#include "keypose/data/tod_io.h"

namespace kp::app {

namespace {

// Fraction of keypoints under each error from 0 to 10 cm, x in cm.
std::vector<cv::Point2d> cumulative(const std::vector<KeypointResult>& ks, int samples) {
  std::vector<double> e;
  for (const auto& k : ks) e.push_back(k.error_mm);
  std::sort(e.begin(), e.end());
  std::vector<cv::Point2d> pts;
  for (int i = 0; i <= samples; ++i) {
    const double t = kAucRangeMm * i / samples;
    const auto under = static_cast<double>(std::upper_bound(e.begin(), e.end(), t) - e.begin());
    pts.emplace_back(t / 10.0, e.empty() ? 0.0 : under / static_cast<double>(e.size()));
  }
  return pts;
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
  const cv::Rect frame(70, 40, 630, 380);
  cv::Mat img(frame.y + frame.height + height_below_frame(rows) + 8, 720, CV_8UC3, cv::Scalar(255, 255, 255));
  Panel p;
  p.frame = frame;
  p.title = "fraction of keypoints under the error";
  p.x_label = "3D keypoint error (cm)";
  p.x_max = kAucRangeMm / 10.0;
  p.x_ticks = p.y_ticks = 10;
  p.fixed_y = true;
  p.legend = Panel::Legend::below;  // a good model's curve fills the top left, the baseline's the bottom right
  const int samples = p.frame.width;
  const cv::Scalar colours[] = {{200, 80, 0}, {0, 140, 255}, {40, 160, 40}, {0, 0, 200}, {160, 0, 160}, {120, 120, 0}};
  std::vector<Series> curves;
  if (r.objects.size() > 1) {
    int ci = 0;
    for (const auto& [o, m] : r.objects) {
      std::vector<KeypointResult> ks;
      for (const auto& k : r.keypoints)
        if (object_of(k.source) == o) ks.push_back(k);
      curves.push_back({cumulative(ks, samples), colours[(ci++) % 6], legend(o, m), 1});
    }
  }
  if (baseline)
    curves.push_back(
        {cumulative(baseline->keypoints, samples), {150, 150, 150}, legend("mean baseline", baseline->overall)});
  curves.push_back({cumulative(r.keypoints, samples), {0, 0, 0}, legend(baseline ? "model, all" : "all", r.overall)});
  draw_panel(img, p, curves);
  tod::write_image(png, img);
}

}  // namespace kp::app
