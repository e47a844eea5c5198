// `keypose label serve`: the labeling page and its JSON API over HTTP (cpp-httplib).
//   GET  /                      the page (labeling/web/, embedded)
//   GET  /api/session           LabelSession::session
//   GET  /api/image/<view>      the view's image file
//   POST /api/triangulate       LabelSession::triangulate
//   POST /api/save              LabelSession::save
//   POST /api/done              the labeler is done: serve() returns
// Bad requests get a 4xx status and {"error": "..."}; no request stops the server.
#pragma once

#include <functional>
#include <string>

#include "labeling/label_session.h"

namespace kp::label {

struct ServeOptions {
  std::string host = "127.0.0.1";  // localhost unless told otherwise
  int port = 8080;                 // 0: any free port
  // Called once the socket listens, with the page's URL.
  std::function<void(const std::string& url)> on_listening;
};

// Serves until the page posts /api/done. Throws kp::Error when the port cannot be bound.
void serve(LabelSession& session, const ServeOptions& options);

}  // namespace kp::label
