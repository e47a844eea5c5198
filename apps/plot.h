// Line charts for the PNG plots the apps write (learning curves, error curves): one panel is a
// frame with grid, tick labels, a title, optional axis label, polylines, horizontal reference
// levels, a dashed vertical marker and a legend.
#pragma once

#include <cmath>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace kp::app {

struct Series {
  std::vector<cv::Point2d> points;  // (x, y) in data units
  cv::Scalar colour;
  std::string label;  // empty: not in the legend
  int thickness = 2;
};

struct Panel {
  cv::Rect frame;       // the plot area in the image
  std::string title;    // above the frame
  std::string x_label;  // below the tick labels (optional)
  double x_min = 0, x_max = 1;
  bool log_y = false;    // for losses
  bool fixed_y = false;  // y from y_min to y_max exactly; otherwise fitted to the data (from 0 unless log_y)
  double y_min = 0, y_max = 1;
  int x_ticks = 5, y_ticks = 5;  // about this many: the steps are rounded to 1, 2 or 5 times a power of 10
  double mark_x = NAN;           // a dashed vertical line there (e.g. the best checkpoint)
  // below: under the axis label, one row per series, clear of every curve (the image must have
  // height_below_frame(n) px of room under the frame). clearest: the inside corner whose legend
  // box the curves cross least (a fixed corner once hid a cup model's learning curve).
  enum class Legend { clearest, top_right, top_left, bottom_right, bottom_left, below } legend = Legend::clearest;
};

// Draws the panel; series are polylines, levels horizontal lines at each of their points' y.
void draw_panel(cv::Mat& img, const Panel& p, const std::vector<Series>& series,
                const std::vector<Series>& levels = {});

// Pixels under a panel's frame that its axis labels and n legend rows (Legend::below) take.
int height_below_frame(int legend_rows);

// A short tick label: integers plainly, others with 1-3 significant digits.
std::string tick_label(double v);

// Tick positions for [lo, hi]: multiples of a round step (1, 2 or 5 times a power of ten) giving
// about `count` intervals; on a log axis 1, 2 and 5 times each power of ten (or powers alone).
std::vector<double> nice_ticks(double lo, double hi, int count, bool log_scale = false);

}  // namespace kp::app
