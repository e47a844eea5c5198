#include "apps/report.h"

#include <cstdio>

namespace kp::app {

void print_report(const EvalReport& r, const char* title) {
  std::printf("%s\n%-22s %8s %10s %9s %8s %9s %10s\n", title, "object", "samples", "MAE (mm)", "<2cm (%)", "AUC",
              "UV (px)", "disp (px)");
  auto row = [](const std::string& name, const MetricSummary& m) {
    std::printf("%-22s %8d %10.2f %9.1f %8.3f %9.2f %10.2f\n", name.c_str(), m.samples, m.mae_mm, 100 * m.under_2cm,
                m.auc_10cm, m.uv_px, m.disparity_px);
  };
  if (r.objects.size() > 1)
    for (const auto& [o, m] : r.objects) row(o, m);
  row("all", r.overall);
  if (!r.dropped.empty()) std::printf("(%zu frame(s) left out by the crop edge rule)\n", r.dropped.size());
}

void print_find_report(const FindReport& r, double min_score) {
  print_report(r.eval, "\ncrops placed by the finder (no labels):");
  std::printf(
      "finder (score >= %.2f): found in %d of %d frames (%.1f %%); found centre to the labelled centroid "
      "median %.1f px, 95th percentile %.1f px, %.1f %% within 10 px (model camera)\n",
      min_score, r.frames - static_cast<int>(r.missed.size()), r.frames, 100 * r.found_share(), r.center_median_px,
      r.center_p95_px, 100 * r.within_10px);
  std::printf(
      "  (the map's peak, before the crop moved to the predicted keypoints: median %.1f px, %.1f %% within 10 px)\n",
      r.peak_median_px, 100 * r.peak_within_10px);
  if (r.object_free > 0)
    std::printf("object-free frames: %zu false find(s) in %d (%.1f %%)\n", r.false_finds.size(), r.object_free,
                100 * r.false_find_share());
  else
    std::printf("object-free frames: none in these sequences (keypose synth corpus --object-free-frames)\n");
  std::printf("search: %.2f ms device time per frame\n", r.ms_per_frame);
}

void print_symmetric_bins(const std::vector<SymmetricBin>& bins, const std::vector<int>& sym) {
  std::printf(
      "\nsymmetric pair (%d, %d) by its direction in the image (0 deg: side by side, 90: one above the other)\n",
      sym.at(0), sym.at(1));
  std::printf("%-12s %8s %8s %16s %22s\n", "direction", "samples", "spread", "pair error (mm)",
              "direction error (deg)");
  for (const auto& b : bins) {
    char range[32];
    std::snprintf(range, sizeof range, "%.0f-%.0f deg", b.from_deg, b.to_deg);
    if (b.samples == 0)
      std::printf("%-12s %8d %8s %16s %22s\n", range, 0, "-", "-", "-");
    else
      std::printf("%-12s %8d %8.2f %16.1f %22.1f\n", range, b.samples, b.spread, b.pair_mae_mm, b.direction_error_deg);
  }
}

}  // namespace kp::app
