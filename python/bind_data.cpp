// The dataset side of the module: keypose.Camera (a data_params.pbtxt's camera), and TOD folders
// read as `keypose data inspect` reads them (read_sequence, read_dataset): frames with their image
// paths, and each camera's keypoints in pixels and disparity, camera and world coordinates.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <optional>

#include "keypose/data/depth_io.h"
#include "keypose/data/tod_io.h"
#include "python/bindings.h"
#include "python/numpy_arrays.h"

namespace kp::py_module {

namespace {

// Points given as (3,) or (N, 3), each row through `f`, returned in the same shape.
template <class F>
py::array_t<double> map_rows(const py::array_t<double, py::array::c_style | py::array::forcecast>& in,
                             const std::string& name, F f) {
  const bool single = in.ndim() == 1;
  if (!((single && in.shape(0) == 3) || (in.ndim() == 2 && in.shape(1) == 3)))
    throw py::value_error(name + ": expected 3 numbers or an Nx3 array");
  const py::ssize_t n = single ? 1 : in.shape(0);
  std::vector<Eigen::Vector3d> out;
  for (py::ssize_t i = 0; i < n; ++i) {
    const double* p = in.data() + 3 * i;
    out.push_back(f(Eigen::Vector3d(p[0], p[1], p[2])));
  }
  py::array_t<double> a = array_from_points(out);
  return single ? py::array_t<double>(a.attr("reshape")(3)) : a;
}

std::vector<Eigen::Vector3d> view_points(const tod::View& v, int which) {
  std::vector<Eigen::Vector3d> p;
  for (std::size_t i = 0; i < v.keypoints.size(); ++i) {
    const auto& k = v.keypoints[i];
    p.push_back(which == 0   ? Eigen::Vector3d(k.u, k.v, v.camera.disparity(k.z))
                : which == 1 ? v.camera_point(i)
                             : v.world_point(i));
  }
  return p;
}

py::object optional_path(const tod::fs::path& p) { return p.empty() ? py::object(py::none()) : py::cast(p); }

}  // namespace

void bind_data(py::module_& m) {
  py::class_<tod::CameraModel>(m, "Camera", "A rectified stereo camera: pinhole intrinsics, baseline, image size")
      .def(py::init([](double fx, double fy, double cx, double cy, double baseline, int resx, int resy) {
             if (!(fx > 0 && fy > 0 && baseline > 0 && resx > 0 && resy > 0))
               throw py::value_error("Camera: fx, fy, baseline, resx and resy must be positive");
             for (double x : {fx, fy, cx, cy, baseline})
               if (!std::isfinite(x)) throw py::value_error("Camera: every value must be a finite number");
             return tod::CameraModel{fx, fy, cx, cy, baseline, resx, resy};
           }),
           py::kw_only(), py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"), py::arg("baseline"),
           py::arg("resx"), py::arg("resy"), "Pixels, and the baseline in metres")
      .def_static(
          "from_pbtxt", [](const std::filesystem::path& path) { return tod::read_data_params(path).camera; },
          py::arg("path"), "The camera of a data_params.pbtxt (the dataset's, or keypose calibrate's)")
      .def_readonly("fx", &tod::CameraModel::fx)
      .def_readonly("fy", &tod::CameraModel::fy)
      .def_readonly("cx", &tod::CameraModel::cx)
      .def_readonly("cy", &tod::CameraModel::cy)
      .def_readonly("baseline", &tod::CameraModel::baseline, "metres")
      .def_readonly("resx", &tod::CameraModel::resx)
      .def_readonly("resy", &tod::CameraModel::resy)
      .def_property_readonly("K", &tod::CameraModel::K, "3x3 intrinsic matrix")
      .def_property_readonly("Q", &tod::CameraModel::Q, "4x4: [X Y Z W] = Q [u v d 1]")
      .def(
          "disparity", [](const tod::CameraModel& c, double z) { return c.disparity(z); }, py::arg("z"),
          "Disparity (px) at depth z (m)")
      .def(
          "uvd_to_xyz",
          [](const tod::CameraModel& c, const py::array_t<double, py::array::c_style | py::array::forcecast>& uvd) {
            return map_rows(uvd, "uvd", [&](const Eigen::Vector3d& p) { return c.uvd_to_xyz(p); });
          },
          py::arg("uvd"), "u, v, disparity (px) -> camera-frame x, y, z (m); (3,) or (N, 3)")
      .def(
          "xyz_to_uvd",
          [](const tod::CameraModel& c, const py::array_t<double, py::array::c_style | py::array::forcecast>& xyz) {
            return map_rows(xyz, "xyz", [&](const Eigen::Vector3d& p) { return c.xyz_to_uvd(p); });
          },
          py::arg("xyz"), "camera-frame x, y, z (m) -> u, v, disparity (px); (3,) or (N, 3)")
      .def("__repr__", [](const tod::CameraModel& c) {
        return "<keypose.Camera fx=" + std::to_string(c.fx) + " cx=" + std::to_string(c.cx) +
               " cy=" + std::to_string(c.cy) + " baseline=" + std::to_string(c.baseline) + " " +
               std::to_string(c.resx) + "x" + std::to_string(c.resy) + ">";
      });

  py::class_<tod::View>(m, "View", "One camera's view of the keypoints (a NNNNNN_{L,R}.pbtxt target)")
      .def_readonly("camera", &tod::View::camera)
      .def_readonly("world_to_camera", &tod::View::world_to_camera, "4x4")
      .def_property_readonly(
          "uvd", [](const tod::View& v) { return array_from_points(view_points(v, 0)); },
          "Kx3: u, v (px) and disparity (px)")
      .def_property_readonly(
          "camera_xyz", [](const tod::View& v) { return array_from_points(view_points(v, 1)); },
          "Kx3: camera frame, metres")
      .def_property_readonly(
          "world_xyz", [](const tod::View& v) { return array_from_points(view_points(v, 2)); },
          "Kx3: world (board) frame, metres")
      .def_property_readonly(
          "visible",
          [](const tod::View& v) {
            py::array_t<bool> out(static_cast<py::ssize_t>(v.keypoints.size()));
            for (std::size_t i = 0; i < v.keypoints.size(); ++i)
              out.mutable_at(static_cast<py::ssize_t>(i)) = v.keypoints[i].visible;
            return out;
          },
          "K booleans");

  py::class_<tod::Frame>(m, "Frame", "One stereo frame of a sequence, with its labels")
      .def_readonly("id", &tod::Frame::id, "'000001'")
      .def_readonly("left_image", &tod::Frame::left_image)
      .def_readonly("right_image", &tod::Frame::right_image)
      .def_property_readonly("left_labels", [](const tod::Frame& f) { return optional_path(f.left_labels_file); })
      .def_property_readonly("right_labels", [](const tod::Frame& f) { return optional_path(f.right_labels_file); })
      .def_property_readonly("mask", [](const tod::Frame& f) { return optional_path(f.mask); })
      .def_property_readonly("border", [](const tod::Frame& f) { return optional_path(f.border); })
      .def_readonly("labelled", &tod::Frame::labelled, "False for a raw pair (read with labels=False)")
      .def_property_readonly(
          "left", [](const tod::Frame& f) { return f.left.kp_target; }, "The left camera's View")
      .def_property_readonly(
          "right", [](const tod::Frame& f) { return f.right.kp_target; }, "The right camera's View")
      .def_property_readonly(
          "proj_targets", [](const tod::Frame& f) { return f.left.proj_targets; },
          "Other frames' views of the same keypoints (the projection loss's targets)")
      .def_property_readonly("mirrored", [](const tod::Frame& f) { return f.left.mirrored; })
      .def("__repr__", [](const tod::Frame& f) { return "<keypose.Frame " + f.id + ">"; });

  py::class_<tod::Sequence>(m, "Sequence", "One TOD sequence folder (<object>/texture_<T>_pose_<P>)")
      .def_readonly("path", &tod::Sequence::dir)
      .def_readonly("object", &tod::Sequence::object)
      .def_readonly("name", &tod::Sequence::name)
      .def_property_readonly("camera", [](const tod::Sequence& s) { return s.params.camera; })
      .def_property_readonly("num_kp", [](const tod::Sequence& s) { return s.params.num_kp; })
      .def_property_readonly("resolution",
                             [](const tod::Sequence& s) { return py::make_tuple(s.params.resx, s.params.resy); })
      .def_property_readonly("frames",
                             [](const py::object& self) {
                               py::list out;
                               for (const auto& f : self.cast<const tod::Sequence&>().frames)
                                 out.append(py::cast(&f, py::return_value_policy::reference_internal, self));
                               return out;
                             })
      .def(
          "load_images",
          [](const tod::Sequence& s, const tod::Frame& f) {
            tod::StereoImages im;
            {
              const py::gil_scoped_release release;
              im = tod::load_images(s, f);
            }
            return py::make_tuple(array_from_image(im.left), array_from_image(im.right));
          },
          py::arg("frame"), "The frame's left and right images as HxWx3 uint8 arrays (BGR), checked against the camera")
      .def(
          "load_depth",
          [](const tod::Sequence& s, const tod::Frame& f, const std::string& source) {
            const std::optional<tod::DepthSource> which = tod::parse_depth_source(source);
            if (!which) throw py::value_error("source: expected 'sensor' or 'opaque', got '" + source + "'");
            cv::Mat depth;
            {
              const py::gil_scoped_release release;
              depth = tod::read_depth(tod::depth_path(s.dir, f.id, *which), s.params.camera.resx, s.params.camera.resy);
            }
            return array_from_depth(depth);
          },
          py::arg("frame"), py::arg("source") = "sensor",
          "The frame's depth registered with the left image as an HxW float32 array of metres (0: no return): "
          "'sensor' (NNNNNN_Dt.exr, the transparent object as a depth camera sees it) or 'opaque' (NNNNNN_Do.exr, "
          "its opaque twin's), as keypose synth corpus --registered-depth writes them and a densefusion model "
          "reads them (predict's depth=). Raises keypose.Error naming the file when it is missing or not the "
          "camera's size.")
      .def("__len__", [](const tod::Sequence& s) { return s.frames.size(); })
      .def("__repr__", [](const tod::Sequence& s) {
        return "<keypose.Sequence " + s.object + "/" + s.name + ", " + std::to_string(s.frames.size()) + " frames>";
      });

  py::class_<tod::Dataset>(m, "Dataset", "The sequences under one or more folders")
      .def_property_readonly("sequences",
                             [](const py::object& self) {
                               py::list out;
                               for (const auto& s : self.cast<const tod::Dataset&>().sequences)
                                 out.append(py::cast(&s, py::return_value_policy::reference_internal, self));
                               return out;
                             })
      .def_readonly("problems", &tod::Dataset::problems, "Sequences that failed to load, one message each")
      .def_property_readonly("frame_count", &tod::Dataset::frame_count)
      .def("__repr__", [](const tod::Dataset& d) {
        return "<keypose.Dataset of " + std::to_string(d.sequences.size()) + " sequences, " +
               std::to_string(d.frame_count()) + " frames>";
      });

  m.def(
      "read_sequence",
      [](const std::filesystem::path& path, bool labels) {
        const py::gil_scoped_release release;
        return tod::read_sequence(path, labels ? tod::Labels::required : tod::Labels::optional);
      },
      py::arg("path"), py::kw_only(), py::arg("labels") = true,
      "One sequence folder. labels=False also reads raw pairs (NNNNNN_L.png, NNNNNN_R.png and data_params.pbtxt, "
      "no labels). Raises keypose.Error naming the file at fault.");
  m.def(
      "read_dataset",
      [](const py::object& paths, bool labels) {
        std::vector<std::filesystem::path> roots;
        if (py::isinstance<py::str>(paths) || py::hasattr(paths, "__fspath__"))
          roots.push_back(paths.cast<std::filesystem::path>());
        else
          for (const auto& p : py::iter(paths)) roots.push_back(p.cast<std::filesystem::path>());
        const py::gil_scoped_release release;
        return tod::read_dataset(roots, labels ? tod::Labels::required : tod::Labels::optional);
      },
      py::arg("paths"), py::kw_only(), py::arg("labels") = true,
      "Every sequence under one folder or a list of them (a sequence, an object folder or a whole tree); "
      "sequences that fail to load are skipped and listed in problems.");
}

}  // namespace kp::py_module
