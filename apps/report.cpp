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

}  // namespace kp::app
