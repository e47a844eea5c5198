#include "labeling/annotate.h"

#include <cstdlib>
#include <opencv2/highgui.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "keypose/data/image_io.h"

namespace kp::label {

namespace {

struct Session {
  cv::Mat image;
  std::vector<std::optional<Eigen::Vector2d>> points;
  int current = 0;
  double zoom = 1;
  cv::Point2d centre;
};

void on_mouse(int event, int x, int y, int, void* data) {
  auto* s = static_cast<Session*>(data);
  if (event != cv::EVENT_LBUTTONDOWN || s->current >= static_cast<int>(s->points.size())) return;
  // Window pixel -> image pixel through the zoom window.
  const double w = s->image.cols / s->zoom, h = s->image.rows / s->zoom;
  const double x0 = std::clamp(s->centre.x - w / 2, 0.0, s->image.cols - w),
               y0 = std::clamp(s->centre.y - h / 2, 0.0, s->image.rows - h);
  const Eigen::Vector2d p(x0 + x / s->zoom, y0 + y / s->zoom);
  s->points[static_cast<std::size_t>(s->current++)] = p;
  s->centre = {p.x(), p.y()};
}

cv::Mat draw(const Session& s, const std::string& title) {
  cv::Mat canvas = s.image.clone();
  for (std::size_t i = 0; i < s.points.size(); ++i)
    if (s.points[i]) {
      const cv::Point2d p(s.points[i]->x(), s.points[i]->y());
      cv::circle(canvas, p, 6, cv::Scalar(0, 0, 255), 2, cv::LINE_AA);
      cv::putText(canvas, std::to_string(i), p + cv::Point2d(8, -8), cv::FONT_HERSHEY_SIMPLEX, 0.7,
                  cv::Scalar(0, 0, 255), 2);
    }
  const double w = s.image.cols / s.zoom, h = s.image.rows / s.zoom;
  const cv::Rect roi(static_cast<int>(std::clamp(s.centre.x - w / 2, 0.0, s.image.cols - w)),
                     static_cast<int>(std::clamp(s.centre.y - h / 2, 0.0, s.image.rows - h)), static_cast<int>(w),
                     static_cast<int>(h));
  cv::Mat view;
  cv::resize(canvas(roi), view, s.image.size(), 0, 0, cv::INTER_LINEAR);
  cv::putText(view, title, {10, 30}, cv::FONT_HERSHEY_SIMPLEX, 0.8, cv::Scalar(0, 0, 0), 4, cv::LINE_AA);
  cv::putText(view, title, {10, 30}, cv::FONT_HERSHEY_SIMPLEX, 0.8, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
  return view;
}

}  // namespace

void require_display() {
  const char* display = std::getenv("DISPLAY");
  const char* wayland = std::getenv("WAYLAND_DISPLAY");
  KP_REQUIRE((display && *display) || (wayland && *wayland),
             "annotate needs a display to open its windows (DISPLAY is not set); without one write clicks.json by hand "
             "(format in labeling/clicks.h) or take the one `keypose synth` writes");
}

Clicks annotate(const ScanInput& scan, const std::vector<std::string>& views, int keypoints,
                const std::vector<std::string>& names) {
  require_display();
  KP_REQUIRE(keypoints >= 1, "annotate: at least one keypoint");
  Clicks c;
  c.keypoints = keypoints;
  const std::string window = "keypose label annotate";
  cv::namedWindow(window, cv::WINDOW_NORMAL);
  bool stop = false;
  for (std::size_t v = 0; v < views.size() && !stop; ++v) {
    const ScanFrame* f = scan.find(views[v]);
    KP_REQUIRE(f, "annotate: no frame ", views[v], " in ", scan.dir.string());
    Session s;
    s.image = read_image(f->left, ImageMode::color, "the left image");
    s.points.assign(static_cast<std::size_t>(keypoints), std::nullopt);
    s.centre = {s.image.cols / 2.0, s.image.rows / 2.0};
    cv::setMouseCallback(window, on_mouse, &s);
    for (;;) {
      const std::string name = s.current < keypoints ? (s.current < static_cast<int>(names.size())
                                                            ? names[static_cast<std::size_t>(s.current)]
                                                            : "keypoint " + std::to_string(s.current))
                                                     : "done: n for the next view";
      cv::imshow(window, draw(s, detail::concat("view ", v + 1, "/", views.size(), " (", views[v], "): click ", name,
                                                "  [s skip, u undo, +/- zoom, n next, q quit]")));
      const int key = cv::waitKey(30);
      if (key == 'q' || key == 27) {
        stop = true;
        break;
      }
      if (key == 'n' || key == 13 || key == 10) break;
      if (key == 's' && s.current < keypoints) s.points[static_cast<std::size_t>(s.current++)].reset();
      if ((key == 'u' || key == 8) && s.current > 0) s.points[static_cast<std::size_t>(--s.current)].reset();
      if (key == '+' || key == '=') s.zoom = std::min(8.0, s.zoom * 1.5);
      if (key == '-') s.zoom = std::max(1.0, s.zoom / 1.5);
    }
    c.views.push_back({views[v], false, s.points});
  }
  cv::destroyWindow(window);
  return c;
}

}  // namespace kp::label
