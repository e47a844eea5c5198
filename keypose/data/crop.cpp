#include "keypose/data/crop.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace kp::tod {

namespace {
// The reference's do_occlude_crop: the left crop's left edge at centroid - W/2 - (W - H)/2,
// whatever the right offset.
double left_of_centre(const CropSpec& s) { return s.width / 2.0 + (s.width - s.height) / 2.0; }
// A centre far off every image is held there, so that the pixel conversion cannot overflow (a
// centre of 7e9 once wrapped onto a crop inside the image): crop_problem refuses it as off the image.
double bounded(double x, const char* what) {
  KP_REQUIRE(std::isfinite(x), "crop centre ", what, " is ", x, ", not a finite number");
  constexpr double kFarAway = 1e7;
  return std::clamp(x, -kFarAway, kFarAway);
}
}  // namespace

CropWindow crop_window(double u, double v, const CropSpec& s) {
  CropWindow c;
  c.width = s.width;
  c.height = s.height;
  c.left_x = static_cast<int>(std::lround(bounded(u, "u") - left_of_centre(s)));
  c.right_x = c.left_x - s.offset;
  c.top = static_cast<int>(std::lround(bounded(v, "v") - s.height / 2.0));
  return c;
}

CropWindow crop_window_for_box(double x, double y, double w, double h, const CropSpec& s) {
  KP_REQUIRE(w > 0 && h > 0, "crop box ", x, ",", y, ",", w, ",", h, ": width and height must be positive");
  return crop_window(x + w / 2.0, y + h / 2.0, s);
}

CentreRange crop_centre_range(const CropSpec& s, int image_width, int image_height, int margin) {
  const double a = left_of_centre(s);
  return {a + s.offset + margin, image_width - margin - s.width + a, s.height / 2.0 + margin,
          image_height - margin - s.height / 2.0};
}

std::string crop_problem(const CropWindow& c, int image_width, int image_height, int margin) {
  if (c.right_x < margin)
    return detail::concat("right crop starts at x ", c.right_x, ", within ", margin, " px of the left edge");
  if (c.left_x + c.width > image_width - margin)
    return detail::concat("left crop ends at x ", c.left_x + c.width, ", within ", margin, " px of the right edge (",
                          image_width, ")");
  if (c.top < margin) return detail::concat("crops start at y ", c.top, ", within ", margin, " px of the top");
  if (c.top + c.height > image_height - margin)
    return detail::concat("crops end at y ", c.top + c.height, ", within ", margin, " px of the bottom (", image_height,
                          ")");
  return {};
}

void extract_crops(const cv::Mat& left, const cv::Mat& right, const CropWindow& c, cv::Mat& lc, cv::Mat& rc) {
  const std::string why = crop_problem(c, left.cols, left.rows, 0);
  KP_REQUIRE(why.empty(), "crop outside the image: ", why);
  left(cv::Rect(c.left_x, c.top, c.width, c.height)).copyTo(lc);
  right(cv::Rect(c.right_x, c.top, c.width, c.height)).copyTo(rc);
}

}  // namespace kp::tod
