// The network's input window: a crop of the left model image placed by the keypoints' centroid
// and a crop of the right image on the same rows, `offset` px further left (the object sits at a
// disparity of tens of pixels, so both crops hold it). The left crop's left edge is at
// centroid_u - width/2 - (width - height)/2, as the reference places it (120 px for 180x120; the
// object sits height/2 from the left crop's right edge), its top at centroid_v - height/2. The
// right crop's offset is chosen for the disparity range: the object sits at width - height/2 +
// offset - d in the right crop. A sample is dropped when either crop comes within `margin` px of an image edge.
#pragma once

#include <opencv2/core.hpp>
#include <string>

namespace kp::tod {

struct CropSpec {
  int width = 180, height = 120;
  int offset = 30;  // right crop shift to the left, px
  int margin = 10;  // minimum distance from the image edges, px
};

struct CropWindow {
  int left_x = 0;   // left crop's left edge in the model image
  int right_x = 0;  // right crop's left edge (left_x - offset)
  int top = 0;
  int width = 0, height = 0;
};

// The window for an object centred at (u, v) in the left image (centroid or box centre).
CropWindow crop_window(double u, double v, const CropSpec& spec);
// Box x, y, w, h in the left image: the window for its centre.
CropWindow crop_window_for_box(double x, double y, double w, double h, const CropSpec& spec);
// The centres (u, v) whose windows keep `margin` px from the edges of a width x height image:
// u in [u_min, u_max], v in [v_min, v_max] (model image px, up to rounding to whole pixels).
struct CentreRange {
  double u_min = 0, u_max = 0, v_min = 0, v_max = 0;
};
CentreRange crop_centre_range(const CropSpec& spec, int image_width, int image_height, int margin);
// Empty when both crops keep `margin` px from the edges of a width x height image; else why not.
std::string crop_problem(const CropWindow& c, int image_width, int image_height, int margin);

// The two crops, copied out of the model images (the window must fit).
void extract_crops(const cv::Mat& left, const cv::Mat& right, const CropWindow& c, cv::Mat& left_crop,
                   cv::Mat& right_crop);

}  // namespace kp::tod
