#include "python/numpy_arrays.h"

#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <utility>
#include <vector>

namespace kp::py_module {

namespace {

std::string describe(const py::handle& value) {
  if (py::isinstance<py::array>(value)) {
    const auto a = py::reinterpret_borrow<py::array>(value);
    std::ostringstream s;
    s << "an array of shape (";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) s << (i ? ", " : "") << a.shape(i);
    s << (a.ndim() == 1 ? ",)" : ")") << " and dtype " << py::str(a.dtype()).cast<std::string>();
    return s.str();
  }
  return "a " + py::str(value.get_type().attr("__name__")).cast<std::string>();
}

// A new C-ordered array of `shape` (rows first) holding the Mat's rows, continuous or not.
template <typename T>
py::array_t<T> array_from_rows(const cv::Mat& m, std::vector<py::ssize_t> shape) {
  py::array_t<T> out(std::move(shape));
  const std::size_t row_bytes = static_cast<std::size_t>(m.cols) * m.elemSize();
  for (int y = 0; y < m.rows; ++y) std::memcpy(out.mutable_data(y), m.ptr(y), row_bytes);
  return out;
}

}  // namespace

InputImage image_from_array(const py::handle& value, const std::string& name, bool rgb) {
  const std::string expected =
      name + ": expected an HxWx3 uint8 image (" +
      (rgb ? std::string("RGB, as this Predictor was made with rgb=True") : std::string("BGR, as cv2.imread gives")) +
      "), got ";
  if (!py::isinstance<py::array>(value)) throw py::type_error(expected + describe(value));
  auto a = py::reinterpret_borrow<py::array>(value);
  if (a.dtype().num() != py::dtype::of<std::uint8_t>().num()) throw py::type_error(expected + describe(value));
  if (a.ndim() != 3 || a.shape(2) != 3 || a.shape(0) < 1 || a.shape(1) < 1)
    throw py::value_error(expected + describe(value));
  // OpenCV addresses rows of any positive stride, but packed pixels of packed channels only.
  if (a.strides(2) != 1 || a.strides(1) != 3 || a.strides(0) < 3 * a.shape(1))
    a = py::array_t<std::uint8_t, py::array::c_style>(a);  // a copy; throws (MemoryError) where none can be made
  const cv::Mat view(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_8UC3, const_cast<void*>(a.data()),
                     static_cast<std::size_t>(a.strides(0)));
  if (!rgb) return {view, a};
  cv::Mat bgr;
  cv::cvtColor(view, bgr, cv::COLOR_RGB2BGR);
  return {bgr, py::none()};
}

InputImage depth_from_array(const py::handle& value, const std::string& name) {
  const std::string expected = name + ": expected an HxW float32 depth map in metres (0: no return), got ";
  if (!py::isinstance<py::array>(value)) throw py::type_error(expected + describe(value));
  const auto a = py::reinterpret_borrow<py::array>(value);
  const int type = a.dtype().num();
  const bool floating = type == py::dtype::of<float>().num() || type == py::dtype::of<double>().num();
  if (!floating) throw py::type_error(expected + describe(value));
  if (a.ndim() != 2 || a.shape(0) < 1 || a.shape(1) < 1) throw py::value_error(expected + describe(value));
  const py::array_t<float, py::array::c_style | py::array::forcecast> packed(a);
  const cv::Mat view(static_cast<int>(packed.shape(0)), static_cast<int>(packed.shape(1)), CV_32F,
                     const_cast<float*>(packed.data()));
  return {view, packed};
}

py::array_t<std::uint8_t> array_from_image(const cv::Mat& image) {
  return array_from_rows<std::uint8_t>(image, {image.rows, image.cols, 3});
}

py::array_t<float> array_from_depth(const cv::Mat& depth) {
  return array_from_rows<float>(depth, {depth.rows, depth.cols});
}

py::array_t<double> array_from_matrix(const Eigen::MatrixXd& m) {
  py::array_t<double> out({m.rows(), m.cols()});
  auto r = out.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) r(i, j) = m(i, j);
  return out;
}

py::array_t<double> array_from_points(const std::vector<Eigen::Vector3d>& points) {
  py::array_t<double> out({static_cast<py::ssize_t>(points.size()), py::ssize_t{3}});
  auto r = out.mutable_unchecked<2>();
  for (std::size_t i = 0; i < points.size(); ++i)
    for (int j = 0; j < 3; ++j) r(static_cast<py::ssize_t>(i), j) = points[i](j);
  return out;
}

std::vector<double> numbers(const py::handle& value, std::size_t count, const std::string& name) {
  const std::string expected =
      name + ": expected " + std::to_string(count) + " numbers (" + (count == 2 ? "u, v" : "x, y, w, h") + "), got ";
  std::vector<double> out;
  try {
    for (const auto& item : py::iter(value)) out.push_back(item.cast<double>());
  } catch (const py::error_already_set&) {
    throw py::type_error(expected + describe(value));
  } catch (const py::cast_error&) { throw py::type_error(expected + describe(value)); }
  if (out.size() != count) throw py::value_error(expected + std::to_string(out.size()) + " of them");
  for (double v : out)
    if (!std::isfinite(v)) throw py::value_error(name + ": expected finite numbers, got " + std::to_string(v));
  return out;
}

}  // namespace kp::py_module
