#include "labeling/clicks.h"

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_yaml.h"

namespace kp::label {

Clicks clicks_from_json(const nlohmann::json& j, const std::string& where) {
  Clicks c;
  try {
    KP_REQUIRE(j.is_object() && j.value("format", "") == "keypose-clicks", where,
               ": not a clicks file (format keypose-clicks)");
    c.keypoints = static_cast<int>(json_int(j, "keypoints", where, 1, 1024));
    KP_REQUIRE(j.at("views").is_array(), where, ": views must be a list");
    for (const auto& v : j.at("views")) {
      ClickView view;
      KP_REQUIRE(v.is_object() && v.contains("frame") && v["frame"].is_string(), where,
                 ": every view needs a frame id (a string)");
      view.frame = v["frame"];
      const std::string image = v.value("image", "left");
      KP_REQUIRE(image == "left" || image == "right", where, ": view ", view.frame, ": image must be left or right");
      view.right = image == "right";
      const auto& pts = v.at("points");
      KP_REQUIRE(pts.is_array() && static_cast<int>(pts.size()) == c.keypoints, where, ": view ", view.frame, " has ",
                 pts.is_array() ? pts.size() : 0, " points for ", c.keypoints,
                 " keypoints (use null for one not visible)");
      for (const auto& p : pts) {
        if (p.is_null()) {
          view.points.emplace_back();
          continue;
        }
        KP_REQUIRE(p.is_array() && p.size() == 2 && p[0].is_number() && p[1].is_number(), where, ": view ", view.frame,
                   ": a point must be [u, v] or null");
        const Eigen::Vector2d uv(p[0].get<double>(), p[1].get<double>());
        KP_REQUIRE(uv.allFinite(), where, ": view ", view.frame, ": a point is not finite");
        view.points.emplace_back(uv);
      }
      c.views.push_back(std::move(view));
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(detail::concat(where, ": malformed clicks (", e.what(), ")"));
  }
  return c;
}

nlohmann::json clicks_json(const Clicks& c) {
  nlohmann::json j{
      {"format", "keypose-clicks"}, {"version", 1}, {"keypoints", c.keypoints}, {"views", nlohmann::json::array()}};
  for (const auto& v : c.views) {
    nlohmann::json pts = nlohmann::json::array();
    for (const auto& p : v.points) pts.push_back(p ? nlohmann::json{p->x(), p->y()} : nlohmann::json(nullptr));
    j["views"].push_back({{"frame", v.frame}, {"image", v.right ? "right" : "left"}, {"points", pts}});
  }
  return j;
}

Clicks read_clicks(const std::filesystem::path& path) {
  return clicks_from_json(read_json_file(path, "the clicks file"), path.string());
}

void write_clicks(const std::filesystem::path& path, const Clicks& c) {
  const std::string text = clicks_json(c).dump(2) + "\n";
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
