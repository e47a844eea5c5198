#include "labeling/select.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/geometry.h"
#include "keypose/data/image_io.h"
#include "keypose/data/tod_io.h"

namespace kp::label {

std::vector<std::string> select_views(const DetectReport& r, int count) {
  KP_REQUIRE(count >= 2, "select: at least 2 views are needed to triangulate, asked for ", count);
  std::vector<const FramePoses*> posed;
  for (const auto& f : r.frames)
    if (f.ok) posed.push_back(&f);
  KP_REQUIRE(static_cast<int>(posed.size()) >= count, "select: ", posed.size(), " posed frame(s), fewer than the ",
             count, " views asked for");
  std::vector<Eigen::Vector3d> c;
  for (const auto* f : posed) c.push_back(camera_centre(f->world_to_left));
  std::vector<std::string> ids;
  for (std::size_t i : views_to_click(c, static_cast<std::size_t>(count))) ids.push_back(posed[i]->id);
  return ids;
}

void write_previews(const ScanInput& scan, const std::vector<std::string>& views, const std::filesystem::path& dir,
                    int width) {
  std::filesystem::create_directories(dir);
  for (const auto& id : views) {
    const ScanFrame* f = scan.find(id);
    KP_REQUIRE(f, "select: no frame ", id, " in ", scan.dir.string());
    cv::Mat img = read_image(f->left, ImageMode::color, "the left image"), small;
    cv::resize(img, small, cv::Size(width, img.rows * width / img.cols), 0, 0, cv::INTER_AREA);
    cv::putText(small, id, {10, 30}, cv::FONT_HERSHEY_SIMPLEX, 0.9, {0, 0, 0}, 4, cv::LINE_AA);
    cv::putText(small, id, {10, 30}, cv::FONT_HERSHEY_SIMPLEX, 0.9, {255, 255, 255}, 2, cv::LINE_AA);
    tod::write_image(dir / (id + ".png"), small);
  }
}

}  // namespace kp::label
