#include "tags/tag_family.h"

#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h10.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagStandard41h12.h>
#include <apriltag/tagStandard52h13.h>

#include "core/error.h"
#include "tags/board.h"

extern "C" void image_u8_destroy(image_u8_t* im);

namespace kp {

namespace {
struct Entry {
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};
const Entry kEntries[] = {{"tag36h11", tag36h11_create, tag36h11_destroy},
                          {"tag36h10", tag36h10_create, tag36h10_destroy},
                          {"tag25h9", tag25h9_create, tag25h9_destroy},
                          {"tag16h5", tag16h5_create, tag16h5_destroy},
                          {"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy},
                          {"tagStandard52h13", tagStandard52h13_create, tagStandard52h13_destroy}};
}  // namespace

TagFamily::TagFamily(const std::string& name) : name_(name) {
  family_cells(name);  // the same list as the board file: throws with the known names
  for (const auto& e : kEntries)
    if (name == e.name) {
      family_ = e.create();
      destroy_ = e.destroy;
    }
  KP_REQUIRE(family_, "AprilTag family '", name, "' is not available in libapriltag");
}

TagFamily::~TagFamily() {
  if (family_) destroy_(family_);
}

cv::Mat TagFamily::pattern(int id) const {
  KP_REQUIRE(id >= 0 && static_cast<std::uint32_t>(id) < family_->ncodes, name_, ": no tag id ", id, " (0..",
             family_->ncodes - 1, ")");
  image_u8_t* im = apriltag_to_image(family_, id);
  cv::Mat m(im->height, im->width, CV_8UC1);
  for (int y = 0; y < im->height; ++y)
    for (int x = 0; x < im->width; ++x) m.at<uchar>(y, x) = im->buf[y * im->stride + x];
  image_u8_destroy(im);
  return m;
}

}  // namespace kp
