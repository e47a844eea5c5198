#include "labeling/clicks.h"

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_yaml.h"

namespace kp::label {

Clicks read_clicks(const std::filesystem::path& path) {
  const nlohmann::json j = read_json_file(path, "the clicks file");
  Clicks c;
  try {
    KP_REQUIRE(j.value("format", "") == "keypose-clicks", path.string(), ": not a clicks file (format keypose-clicks)");
    c.keypoints = static_cast<int>(json_int(j, "keypoints", path.string(), 1, 1024));
    KP_REQUIRE(c.keypoints >= 1, path.string(), ": keypoints must be at least 1");
    for (const auto& v : j.at("views")) {
      ClickView view;
      view.frame = v.at("frame");
      const std::string image = v.value("image", "left");
      KP_REQUIRE(image == "left" || image == "right", path.string(), ": view ", view.frame,
                 ": image must be left or right");
      view.right = image == "right";
      const auto& pts = v.at("points");
      KP_REQUIRE(static_cast<int>(pts.size()) == c.keypoints, path.string(), ": view ", view.frame, " has ", pts.size(),
                 " points for ", c.keypoints, " keypoints (use null for one not visible)");
      for (const auto& p : pts) {
        if (p.is_null())
          view.points.emplace_back();
        else
          view.points.emplace_back(Eigen::Vector2d(p.at(0).get<double>(), p.at(1).get<double>()));
      }
      c.views.push_back(std::move(view));
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(detail::concat(path.string(), ": malformed clicks file (", e.what(), ")"));
  }
  return c;
}

void write_clicks(const std::filesystem::path& path, const Clicks& c) {
  nlohmann::json j{
      {"format", "keypose-clicks"}, {"version", 1}, {"keypoints", c.keypoints}, {"views", nlohmann::json::array()}};
  for (const auto& v : c.views) {
    nlohmann::json pts = nlohmann::json::array();
    for (const auto& p : v.points) pts.push_back(p ? nlohmann::json{p->x(), p->y()} : nlohmann::json(nullptr));
    j["views"].push_back({{"frame", v.frame}, {"image", v.right ? "right" : "left"}, {"points", pts}});
  }
  const std::string text = j.dump(2) + "\n";
  write_atomically(path, [&](std::ostream& out) { out << text; });
}

void check_clicks_fit_scan(const Clicks& c, const ScanInput& scan, const std::filesystem::path& json) {
  std::string missing;
  int found = 0;
  for (const auto& v : c.views) {
    if (scan.find(v.frame))
      ++found;
    else if (missing.size() < 60)
      missing += (missing.empty() ? "" : ", ") + v.frame;
  }
  KP_REQUIRE(c.views.empty() || found > 0, json.string(), ": none of its frames (", missing, ") is in the scan ",
             scan.dir.string(), "; is it the clicks file of another scan?");
  const int w = scan.camera.resx, h = scan.camera.resy;
  for (const auto& v : c.views)
    for (std::size_t k = 0; k < v.points.size(); ++k) {
      if (!v.points[k]) continue;
      const Eigen::Vector2d& p = *v.points[k];
      // Half a pixel of slack: a click on the border pixel's outer edge is still on the image.
      KP_REQUIRE(p.x() >= -0.5 && p.y() >= -0.5 && p.x() <= w - 0.5 && p.y() <= h - 0.5, json.string(), ": view ",
                 v.frame, " keypoint ", k, " at (", p.x(), ", ", p.y(), ") lies outside the scan's ", w, "x", h,
                 " images (", scan.dir.string(), "); the clicks of another scan or camera?");
    }
}

}  // namespace kp::label
