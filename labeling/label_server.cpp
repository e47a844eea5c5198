#include "labeling/label_server.h"

#include <httplib.h>

#include <fstream>
#include <iterator>

#include "labeling/web_page.h"

namespace kp::label {

namespace {

namespace fs = std::filesystem;

// Requests are clicks: a few kilobytes. Anything far larger is refused before it is parsed.
constexpr std::size_t kMaxRequestBytes = 4 << 20;

const char* content_type(std::string_view path) {
  const auto ends = [&](std::string_view s) {
    return path.size() >= s.size() && path.compare(path.size() - s.size(), s.size(), s) == 0;
  };
  if (ends(".html")) return "text/html; charset=utf-8";
  if (ends(".js")) return "text/javascript; charset=utf-8";
  if (ends(".css")) return "text/css; charset=utf-8";
  if (ends(".png")) return "image/png";
  if (ends(".jpg") || ends(".jpeg")) return "image/jpeg";
  return "application/octet-stream";
}

void reply_json(httplib::Response& res, const nlohmann::json& j, int status = 200) {
  res.status = status;
  res.set_header("Cache-Control", "no-store");
  res.set_content(j.dump(), "application/json");
}

void reply_error(httplib::Response& res, int status, const std::string& message) {
  reply_json(res, {{"error", message}}, status);
}

nlohmann::json request_body(const httplib::Request& req) {
  return parse_request_body(req.get_header_value("Content-Type"), req.body);
}

void serve_file(httplib::Response& res, const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw RequestError(404, "cannot read " + path.string());
  res.set_header("Cache-Control", "private, max-age=3600");
  res.set_content(std::string(std::istreambuf_iterator<char>(in), {}), content_type(path.string()));
}

}  // namespace

const WebFile* find_web_file(std::string_view path) {
  for (const WebFile* f = kWebFiles; f->path; ++f)
    if (path == f->path) return f;
  return nullptr;
}

void serve(LabelSession& session, const ServeOptions& options) {
  httplib::Server server;
  server.set_payload_max_length(kMaxRequestBytes);
  server.set_read_timeout(10, 0);
  // Idle browser connections hold a worker until this runs out; short, so Done ends the server soon.
  server.set_keep_alive_timeout(1);

  const auto page = [](const char* name) {
    return [name](const httplib::Request&, httplib::Response& res) {
      const WebFile* f = find_web_file(name);
      res.set_header("Cache-Control", "no-cache");
      res.set_content(std::string(reinterpret_cast<const char*>(f->data), f->size), content_type(name));
    };
  };
  server.Get("/", page("index.html"));
  server.Get("/page.js", page("page.js"));
  server.Get("/page.css", page("page.css"));
  server.Get("/api/session",
             [&](const httplib::Request&, httplib::Response& res) { reply_json(res, session.session()); });
  server.Get(R"(/api/image/([0-9A-Za-z_.-]{1,64}))", [&](const httplib::Request& req, httplib::Response& res) {
    serve_file(res, session.image(req.matches[1]));
  });
  server.Post("/api/triangulate", [&](const httplib::Request& req, httplib::Response& res) {
    reply_json(res, session.triangulate(request_body(req)));
  });
  server.Post("/api/save", [&](const httplib::Request& req, httplib::Response& res) {
    reply_json(res, session.save(request_body(req)));
  });
  server.Post("/api/done", [&](const httplib::Request&, httplib::Response& res) {
    reply_json(res, {{"done", true}});
    server.stop();  // the listener closes; this response still goes out
  });

  server.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    try {
      std::rethrow_exception(ep);
    } catch (const RequestError& e) { reply_error(res, e.status, e.what()); } catch (const Error& e) {
      reply_error(res, 400, e.what());
    } catch (const std::exception& e) { reply_error(res, 500, std::string("internal error: ") + e.what()); }
  });
  server.set_error_handler(
      httplib::Server::HandlerWithResponse([](const httplib::Request& req, httplib::Response& res) {
        if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;  // ours already says why
        const std::string why = res.status == 404   ? "no such page or API: " + req.method + " " + req.path
                                : res.status == 413 ? "the request is too large (at most 4 MB)"
                                                    : "bad request";
        reply_error(res, res.status, why);
        return httplib::Server::HandlerResponse::Handled;
      }));

  int port = options.port;
  if (port == 0) {
    port = server.bind_to_any_port(options.host);
    KP_REQUIRE(port > 0, "label serve: cannot listen on ", options.host, " (any port)");
  } else {
    KP_REQUIRE(server.bind_to_port(options.host, port), "label serve: cannot listen on ", options.host, ":", port,
               " (in use? give another --port, or --port 0 for any free one)");
  }
  if (options.on_listening)
    options.on_listening(detail::concat("http://", options.host.find(':') != std::string::npos ? "[" : "", options.host,
                                        options.host.find(':') != std::string::npos ? "]" : "", ":", port, "/"));
  KP_REQUIRE(server.listen_after_bind(), "label serve: the server on ", options.host, ":", port,
             " stopped unexpectedly");
}

}  // namespace kp::label
