#include "labeling/label_session.h"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

#include "core/fnv1a.h"
#include "labeling/triangulate.h"

namespace kp::label {

namespace {

namespace fs = std::filesystem;

std::optional<std::string> read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return std::nullopt;
  return std::string(std::istreambuf_iterator<char>(in), {});
}

const nlohmann::json& member(const nlohmann::json& request, const char* key) {
  if (!request.is_object() || !request.contains(key))
    throw RequestError(400, detail::concat("the request has no \"", key, "\""));
  return request[key];
}

}  // namespace

nlohmann::json parse_request_body(const std::string& content_type, const std::string& body) {
  if (content_type.rfind("application/json", 0) != 0)
    throw RequestError(415,
                       "the request body must be JSON (Content-Type: application/json), got '" + content_type + "'");
  try {
    return nlohmann::json::parse(body);
  } catch (const nlohmann::json::exception& e) {
    throw RequestError(400, std::string("the request body is not valid JSON: ") + e.what());
  }
}

std::string content_revision(const std::string& text) { return fnv1a_hex(text); }  // cheap; any edit changes it

LabelSession::LabelSession(ScanInput scan, DetectReport poses, std::vector<std::string> views, SessionOptions options)
    : scan_(std::move(scan)), poses_(std::move(poses)), options_(std::move(options)) {
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(scan_.dir, ec);
  scan_id_ = (ec ? scan_.dir : canonical).string();
  for (const auto& v : views) {
    KP_REQUIRE(scan_.find(v), "label serve: view ", v, " is not a frame of the scan ", scan_.dir.string(),
               " (is select.json from another scan?)");
    views_.push_back({v, false});
  }
  if (fs::exists(options_.clicks)) {
    const Clicks saved = read_clicks(options_.clicks);
    check_clicks_fit_scan(saved, scan_, options_.clicks);
    KP_REQUIRE(options_.keypoints == 0 || options_.keypoints == saved.keypoints, options_.clicks.string(), " has ",
               saved.keypoints, " keypoints per view, but ", options_.keypoints,
               " were asked for; give the same count or another --out");
    options_.keypoints = saved.keypoints;
    for (const auto& v : saved.views)  // clicked frames outside the selection stay visible and saved
      if (scan_.find(v.frame) && !find_view(View{v.frame, v.right}.key())) views_.push_back({v.frame, v.right});
  }
  KP_REQUIRE(options_.keypoints >= 1, "label serve: how many keypoints to click? Give --keypoints N or --cad FILE (",
             options_.clicks.string(), " does not exist yet)");
  KP_REQUIRE(options_.names.empty() || static_cast<int>(options_.names.size()) == options_.keypoints,
             "label serve: ", options_.names.size(), " names for ", options_.keypoints, " keypoints");
  for (int k = static_cast<int>(options_.names.size()); k < options_.keypoints; ++k)
    options_.names.push_back(detail::concat("keypoint ", k));
}

const LabelSession::View* LabelSession::find_view(const std::string& key) const {
  for (const auto& v : views_)
    if (v.key() == key) return &v;
  return nullptr;
}

std::string LabelSession::saved_revision() const {
  const auto text = read_text(options_.clicks);
  return text ? content_revision(*text) : "none";
}

nlohmann::json LabelSession::session() const {
  nlohmann::json views = nlohmann::json::array();
  for (const auto& v : views_) {
    const FramePoses* f = poses_.find(v.frame);
    views.push_back({{"key", v.key()},
                     {"frame", v.frame},
                     {"image", v.right ? "right" : "left"},
                     {"url", "/api/image/" + v.key()},
                     {"width", scan_.camera.resx},
                     {"height", scan_.camera.resy},
                     {"posed", f && f->ok}});
  }
  std::lock_guard<std::mutex> lock(save_mutex_);
  const Clicks saved = fs::exists(options_.clicks) ? read_clicks(options_.clicks) : Clicks{options_.keypoints, {}};
  return {{"format", "keypose-label-session"},
          {"scan", scan_.dir.string()},
          {"scan_id", scan_id_},
          {"keypoints", options_.keypoints},
          {"names", options_.names},
          {"views", views},
          {"clicks", clicks_json(saved)},
          {"clicks_path", options_.clicks.string()},
          {"revision", saved_revision()},
          {"threshold_px", options_.threshold_px},
          {"flag_px", options_.flag_px}};
}

Clicks LabelSession::parse_clicks(const nlohmann::json& request) const {
  Clicks c;
  try {
    c = clicks_from_json(member(request, "clicks"), "the request's clicks");
    check_clicks_fit_scan(c, scan_, "the request's clicks");
  } catch (const RequestError&) { throw; } catch (const Error& e) {
    throw RequestError(400, e.what());
  }
  if (c.keypoints != options_.keypoints)
    throw RequestError(400, detail::concat("the request has ", c.keypoints,
                                           " keypoints per view; this scan is labelled with ", options_.keypoints));
  std::set<std::string> seen;
  for (const auto& v : c.views) {
    const std::string key = View{v.frame, v.right}.key();
    if (!find_view(key))
      throw RequestError(400, "the request's clicks have view " + key + ", which is not one of the page's views");
    if (!seen.insert(key).second) throw RequestError(400, "the request's clicks have view " + key + " twice");
  }
  return c;
}

nlohmann::json LabelSession::triangulate(const nlohmann::json& request) const {
  const Clicks clicks = parse_clicks(request);
  const TriangulateReport r = label::triangulate(clicks, poses_, scan_.camera, options_.threshold_px);
  nlohmann::json kps = nlohmann::json::array(), flagged = nlohmann::json::array();
  for (const auto& k : r.keypoints) {
    nlohmann::json j{{"index", k.index},
                     {"name", options_.names[static_cast<std::size_t>(k.index)]},
                     {"ok", k.ok},
                     {"clicks", k.views.size()},
                     {"problem", k.problem},
                     {"reprojections", nlohmann::json::object()},
                     {"residuals", nlohmann::json::array()}};
    if (k.ok) {
      j["world"] = {k.world.x(), k.world.y(), k.world.z()};
      j["rmse_px"] = k.rmse_px;
      j["sigma_max_mm"] = k.sigma_max_mm;
      for (const auto& v : views_) {
        const FramePoses* f = poses_.find(v.frame);
        if (!f || !f->ok) continue;
        const Eigen::Matrix4d w2c =
            v.right ? tod::right_from_left(f->world_to_left, scan_.camera.baseline) : f->world_to_left;
        const Eigen::Vector2d uv = project_world(scan_.camera, w2c, k.world);
        j["reprojections"][v.key()] = {uv.x(), uv.y()};
      }
      for (const auto& v : k.views) {
        const std::string key = View{v.frame, v.right}.key();
        const bool flag = v.residual_px > options_.flag_px;
        j["residuals"].push_back({{"view", key}, {"residual_px", v.residual_px}, {"flagged", flag}});
        if (flag) flagged.push_back({{"keypoint", k.index}, {"view", key}, {"residual_px", v.residual_px}});
      }
    }
    kps.push_back(std::move(j));
  }
  return {{"accepted", r.accepted},      {"rejection", r.rejection}, {"threshold_px", r.threshold_px},
          {"flag_px", options_.flag_px}, {"unposed", r.unposed},     {"keypoints", kps},
          {"flagged", flagged}};
}

nlohmann::json LabelSession::save(const nlohmann::json& request) {
  const nlohmann::json& id = member(request, "scan_id");
  if (!id.is_string() || id.get<std::string>() != scan_id_)
    throw RequestError(409,
                       detail::concat("this page labels scan ", id.is_string() ? id.get<std::string>() : id.dump(),
                                      ", but the server labels ", scan_id_, ": nothing was saved; reload the page"));
  Clicks clicks = parse_clicks(request);
  const nlohmann::json& revision = member(request, "revision");
  std::lock_guard<std::mutex> lock(save_mutex_);
  if (!revision.is_string() || revision.get<std::string>() != saved_revision())
    throw RequestError(409, clicks_path().string() +
                                " was saved from another page (or changed on disk) since this page loaded it: nothing "
                                "was saved; reload the page to see the newer clicks");
  clicks.views.erase(std::remove_if(clicks.views.begin(), clicks.views.end(),
                                    [](const ClickView& v) {
                                      return std::none_of(v.points.begin(), v.points.end(),
                                                          [](const auto& p) { return p.has_value(); });
                                    }),
                     clicks.views.end());
  if (!clicks_path().parent_path().empty()) fs::create_directories(clicks_path().parent_path());
  write_clicks(clicks_path(), clicks);
  return {{"revision", saved_revision()}, {"path", clicks_path().string()}, {"views", clicks.views.size()}};
}

fs::path LabelSession::image(const std::string& key) const {
  const View* v = find_view(key);
  if (!v) throw RequestError(404, "no view " + key + " on this page");
  const ScanFrame* f = scan_.find(v->frame);
  return v->right ? f->right : f->left;
}

}  // namespace kp::label
