#include "apps/learning_curve.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "apps/plot.h"
#include "keypose/data/tod_io.h"

namespace kp::app {

bool plot_learning_curve(const std::filesystem::path& log, const std::filesystem::path& png) {
  std::ifstream in(log);
  if (!in) return false;
  Series loss{{}, {200, 80, 0}, "training loss"};
  Series mae{{}, {0, 0, 0}, "validation"}, uv{{}, {200, 80, 0}, "UV (validation)"},
      disp{{}, {0, 120, 230}, "disparity (validation)"};
  Series base_mae{{}, {160, 160, 160}, "predict-the-mean", 1}, base_uv{{}, {230, 180, 140}, "UV, mean", 1},
      base_disp{{}, {140, 190, 240}, "disparity, mean", 1};
  // Watched data (keypose train --watch): its 3D MAE beside validation's; it picks no checkpoint.
  Series watch{{}, {40, 40, 220}, "watched"}, watch_base{{}, {170, 170, 240}, "watched: predict-the-mean", 1};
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
    for (auto [key, s] : {std::pair{"watch", &watch}, std::pair{"watch_baseline", &watch_base}})
      if (j.contains(key)) s->points.emplace_back(step, j[key]["overall"].value("mae_mm", NAN));
    for (auto [key, m, u, d] :
         {std::tuple{"validation", &mae, &uv, &disp}, std::tuple{"baseline", &base_mae, &base_uv, &base_disp}}) {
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
  Panel p;
  p.frame = cv::Rect(left, 40, w - left - 30, ph);
  p.x_max = max_step;
  p.mark_x = best_step >= 0 ? best_step : NAN;
  p.log_y = true;
  p.title = "training loss (log scale) against step";
  draw_panel(img, p, {loss});
  if (panels == 3) {
    p.log_y = false;
    mae.label = best_step >= 0 ? "validation (best " + tick_label(best) + " mm at " + tick_label(best_step) + ")"
                               : "validation";
    p.frame += cv::Point(0, ph + gap);
    if (watch.points.empty()) {
      p.title = "validation 3D MAE (mm); dashes: the best checkpoint";
      draw_panel(img, p, {mae}, {base_mae});
    } else {
      p.title = "3D MAE (mm) of validation and of the watched data; dashes: the best checkpoint (by validation)";
      draw_panel(img, p, {mae, watch}, {base_mae, watch_base});
    }
    p.frame += cv::Point(0, ph + gap);
    p.title = "validation image (UV) and disparity error (px)";
    draw_panel(img, p, {uv, disp}, {base_uv, base_disp});
  }
  cv::putText(img, "step", {w / 2, img.rows - 14}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  tod::write_image(png, img);
  return true;
}

}  // namespace kp::app
