// What the labeling page talks to, without the HTTP: the scan's selected views, the clicks saved
// so far, live triangulation of the page's current clicks (the same code as `label triangulate`)
// with every keypoint reprojected into every view, and saving clicks.json with checks that the
// page belongs to this scan and saw the latest save. The server (label_server.h) maps requests
// onto these calls; every call takes and returns JSON.
#pragma once

#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/error.h"
#include "labeling/clicks.h"
#include "labeling/detect.h"
#include "labeling/scan_input.h"

namespace kp::label {

// A request the session refuses; `status` is the HTTP status to answer with (400, 404, 409).
struct RequestError : Error {
  RequestError(int status, const std::string& message) : Error(message), status(status) {}
  int status;
};

struct SessionOptions {
  std::filesystem::path clicks;    // where clicks.json is read from and saved to
  int keypoints = 0;               // 0: from the saved clicks
  std::vector<std::string> names;  // keypoint names (default "keypoint K")
  double threshold_px = 5;         // `label triangulate`'s rejection rule
  double flag_px = 4;              // a click this far from its keypoint's reprojection is flagged
};

class LabelSession {
 public:
  // `views`: the frames to click (select.json's); frames of saved clicks outside them are added.
  LabelSession(ScanInput scan, DetectReport poses, std::vector<std::string> views, SessionOptions options);

  // GET /api/session: scan, keypoints and names, views with sizes, the saved clicks, revision.
  nlohmann::json session() const;
  // POST /api/triangulate {"clicks": ...}: each keypoint triangulated, reprojected into every view,
  // its residual per clicked view (flagged beyond flag_px), and triangulate's verdict.
  nlohmann::json triangulate(const nlohmann::json& request) const;
  // POST /api/save {"scan_id", "revision", "clicks"}: writes clicks.json atomically and returns
  // the new revision; a page of another scan, or one that has not seen the latest save, is refused.
  nlohmann::json save(const nlohmann::json& request);
  // The image file of view `key` ("000012_L"; RequestError 404 for one that is not a view).
  std::filesystem::path image(const std::string& key) const;

  const std::string& scan_id() const { return scan_id_; }
  const std::filesystem::path& clicks_path() const { return options_.clicks; }
  int keypoints() const { return options_.keypoints; }

 private:
  struct View {
    std::string frame;
    bool right = false;
    std::string key() const { return frame + (right ? "_R" : "_L"); }  // "000012_L"
  };
  const View* find_view(const std::string& key) const;
  Clicks parse_clicks(const nlohmann::json& request) const;
  std::string saved_revision() const;

  ScanInput scan_;
  DetectReport poses_;
  std::vector<View> views_;
  SessionOptions options_;
  std::string scan_id_;
  mutable std::mutex save_mutex_;
};

// A request's body as JSON: RequestError 415 unless `content_type` is JSON, 400 unless it parses.
nlohmann::json parse_request_body(const std::string& content_type, const std::string& body);

// A revision for `text`: the same text, the same revision ("none" for no file).
std::string content_revision(const std::string& text);

}  // namespace kp::label
