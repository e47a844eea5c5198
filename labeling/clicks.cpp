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
    c.keypoints = j.at("keypoints");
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

}  // namespace kp::label
