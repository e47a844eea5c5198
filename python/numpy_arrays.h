// NumPy arrays in and out of the module: images and depth maps into cv::Mat (no copy where the
// array's layout is one OpenCV can address), matrices and points out as float64 arrays. Wrong
// shapes and dtypes raise TypeError or ValueError naming the argument, before any work starts.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace kp::py_module {

namespace py = pybind11;

// An image argument as the predictor takes it: 8-bit BGR. `array` keeps the memory `mat` views
// (the caller's array, or a copy when its layout needed one) alive while the device works.
struct InputImage {
  cv::Mat mat;
  py::object array;
};
// HxWx3 uint8; rows may be padded (any row stride), pixels and channels must be packed, else the
// array is copied once. With `rgb` the channels are reversed into a new image (one copy).
InputImage image_from_array(const py::handle& value, const std::string& name, bool rgb);
// HxW float32 metres (0: no return), as NNNNNN_Do.exr holds it; float64 is converted.
InputImage depth_from_array(const py::handle& value, const std::string& name);

// A copy of an 8-bit BGR image as an HxWx3 uint8 array.
py::array_t<std::uint8_t> array_from_image(const cv::Mat& image);
// A copy of a CV_32F depth image as an HxW float32 array.
py::array_t<float> array_from_depth(const cv::Mat& depth);
// A copy of a matrix as a row-major float64 array of its shape.
py::array_t<double> array_from_matrix(const Eigen::MatrixXd& m);
// Points as an Nx3 float64 array.
py::array_t<double> array_from_points(const std::vector<Eigen::Vector3d>& points);
// A length-2 sequence of numbers (a centre u, v), or a length-4 one (a box x, y, w, h).
std::vector<double> numbers(const py::handle& value, std::size_t count, const std::string& name);

}  // namespace kp::py_module
