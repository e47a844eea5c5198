// keypose.Predictor and keypose.Prediction: kp::Predictor (keypose/predictor.h) with NumPy
// images. The GIL is released while the device works, so other Python threads run meanwhile;
// calls on one Predictor are serialised by it (one Vulkan queue), calls on two run side by side.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>

#include "core/error.h"
#include "keypose/predictor.h"
#include "python/bindings.h"
#include "python/numpy_arrays.h"

namespace kp::py_module {

namespace {

// A prediction with, when the finder placed its crop, where and how surely it found the object.
struct PyPrediction {
  Prediction p;
  std::optional<FoundObject> found;
};

struct PyPredictor {
  std::unique_ptr<Predictor> predictor;
  std::filesystem::path model_dir;
  bool rgb = false;
};

// One pair's request and the arrays whose memory it views.
struct Pair {
  PredictRequest request;
  std::vector<py::object> keep;
  bool searched = false;
};

Pair make_pair(const PyPredictor& self, const py::handle& left, const py::handle& right, const tod::CameraModel& camera,
               const py::handle& center, const py::handle& box, const py::handle& depth, const std::string& where) {
  Pair pair;
  InputImage l = image_from_array(left, where + "left", self.rgb),
             r = image_from_array(right, where + "right", self.rgb);
  pair.request.left = l.mat;
  pair.request.right = r.mat;
  pair.keep = {l.array, r.array};
  pair.request.camera = camera;
  if (!center.is_none() && !box.is_none())
    throw py::value_error(where + "give center or box, not both (a box's centre is where the crop goes)");
  if (!center.is_none()) {
    const auto c = numbers(center, 2, where + "center");
    pair.request.center = {c[0], c[1]};
  } else if (!box.is_none()) {
    const auto b = numbers(box, 4, where + "box");
    pair.request.center = box_center(b[0], b[1], b[2], b[3]);
  } else {
    pair.searched = true;
  }
  const bool reads_depth = self.predictor->spec().densefusion;
  if (reads_depth && depth.is_none())
    throw py::value_error(where + "depth: the model in " + self.model_dir.string() +
                          " is the RGB-D baseline (network: densefusion), which needs the depth registered with the "
                          "left image (an HxW float32 array in metres)");
  if (!reads_depth && !depth.is_none())
    throw py::value_error(where + "depth: the model in " + self.model_dir.string() +
                          " is KeyPose's, which takes the stereo pair alone; leave depth out");
  if (!depth.is_none()) {
    InputImage d = depth_from_array(depth, where + "depth");
    pair.request.depth = d.mat;
    pair.keep.push_back(d.array);
  }
  return pair;
}

void require_finder(const PyPredictor& self) { self.predictor->require_finder("center=(u, v) or box=(x, y, w, h)"); }

FindOptions find_options(bool all, double min_score) {
  if (!(min_score >= 0 && min_score <= 1))
    throw py::value_error("min_score: expected a number from 0 to 1, got " + std::to_string(min_score));
  FindOptions o;
  o.all = all;
  o.min_score = min_score;
  return o;
}

// Each pair at its centre (one forward pass for all of them) or, without one, found first (the
// best object; None where none scores min_score), in the pairs' order.
std::vector<std::optional<PyPrediction>> predict_pairs(PyPredictor& self, const std::vector<Pair>& pairs,
                                                       double min_score) {
  std::vector<PredictRequest> requests;
  std::vector<bool> searched;
  for (const Pair& p : pairs) {
    requests.push_back(p.request);
    searched.push_back(p.searched);
  }
  if (std::find(searched.begin(), searched.end(), true) != searched.end()) require_finder(self);
  const FindOptions options = find_options(false, min_score);
  std::vector<PairOutcome> outcomes;
  {
    const py::gil_scoped_release release;
    outcomes = self.predictor->predict_or_find(requests, searched, options);
  }
  std::vector<std::optional<PyPrediction>> out;
  for (PairOutcome& o : outcomes) {
    Prediction* p = o.prediction();
    if (!p)
      out.emplace_back();
    else
      out.push_back(
          PyPrediction{std::move(*p), o.finding ? std::optional(o.finding->search.found.front()) : std::nullopt});
  }
  return out;
}

// A per-pair argument of a batch call: None for every pair, one value for every pair (a Camera:
// `single`), or an iterable of one per pair.
py::list per_pair(const py::handle& value, std::size_t n, const std::string& name, const py::handle& single = {}) {
  py::list l;
  if (value.is_none() || (single && py::isinstance(value, single))) {
    for (std::size_t i = 0; i < n; ++i) l.append(value);
    return l;
  }
  for (const auto& item : py::iter(value)) l.append(item);
  if (l.size() != n)
    throw py::value_error(name + ": expected " + std::to_string(n) + " entries (one per pair), got " +
                          std::to_string(l.size()));
  return l;
}

// One of each keypoint's vectors, as a Kx3 array.
py::array_t<double> keypoint_points(const Prediction& p, Eigen::Vector3d KeypointPrediction::*field) {
  std::vector<Eigen::Vector3d> points;
  for (const auto& k : p.keypoints) points.push_back(k.*field);
  return array_from_points(points);
}

}  // namespace

void bind_predictor(py::module_& m) {
  py::class_<PyPrediction>(m, "Prediction", "The keypoints of one object in one stereo pair")
      .def_property_readonly(
          "uvd", [](const PyPrediction& s) { return keypoint_points(s.p, &KeypointPrediction::uvd_image); },
          "Kx3: u, v (left image pixels) and disparity (px) of each keypoint")
      .def_property_readonly(
          "uvd_model", [](const PyPrediction& s) { return keypoint_points(s.p, &KeypointPrediction::uvd_model); },
          "Kx3: the same in the model camera's image (what the network predicted)")
      .def_property_readonly(
          "xyz", [](const PyPrediction& s) { return keypoint_points(s.p, &KeypointPrediction::xyz); },
          "Kx3: each keypoint in the left camera's frame, metres")
      .def_property_readonly(
          "spread",
          [](const PyPrediction& s) -> py::object {
            if (s.p.keypoints.empty() || !s.p.keypoints.front().spread_px) return py::none();
            py::array_t<double> out(static_cast<py::ssize_t>(s.p.keypoints.size()));
            for (std::size_t i = 0; i < s.p.keypoints.size(); ++i)
              out.mutable_at(static_cast<py::ssize_t>(i)) = s.p.keypoints[i].spread_px.value_or(0);
            return out;
          },
          "K: the integral head's spread about each keypoint (RMS, original pixels; small: a sharp peak); "
          "None for the regression head")
      .def_property_readonly(
          "pose",
          [](const PyPrediction& s) -> py::object {
            return s.p.pose ? py::object(array_from_matrix(s.p.pose->object_to_camera)) : py::object(py::none());
          },
          "4x4 object-to-camera transform fitted to the CAD keypoints (Predictor(cad=...)); None without")
      .def_property_readonly(
          "pose_rms",
          [](const PyPrediction& s) -> py::object {
            return s.p.pose ? py::object(py::float_(s.p.pose->rms_m)) : py::object(py::none());
          },
          "The pose fit's keypoint residual, metres; None without a pose")
      .def_property_readonly(
          "pose_determined",
          [](const PyPrediction& s) -> py::object {
            return s.p.pose ? py::object(py::bool_(s.p.pose->determined)) : py::object(py::none());
          },
          "False where fewer than 3 non-collinear keypoints leave the rotation about their line open")
      .def_property_readonly(
          "crop",
          [](const PyPrediction& s) {
            const auto& c = s.p.crop_in_image;
            return py::make_tuple(c.x, c.y, c.width, c.height);
          },
          "The left crop the network saw: x, y, w, h in left image pixels")
      .def_property_readonly(
          "device_ms", [](const PyPrediction& s) { return s.p.device_ms; },
          "The forward pass's device time (shared by the pairs of one call)")
      .def_property_readonly(
          "familiarity",
          [](const PyPrediction& s) -> py::object {
            if (!s.p.familiarity) return py::none();
            py::dict d;
            d["features"] = s.p.familiarity->features;
            d["mirror"] = s.p.familiarity->mirror ? py::object(py::float_(*s.p.familiarity->mirror)) : py::none();
            d["unfamiliar"] = s.p.familiarity->unfamiliar();
            return d;
          },
          "How like the training crops this crop is ({'features', 'mirror': ratios to the threshold, "
          "'unfamiliar': either over 1}); None without the check")
      .def_property_readonly(
          "mirror_averaged", [](const PyPrediction& s) { return s.p.mirror_averaged; },
          "Averaged with the mirror image's prediction (test-time mirroring)")
      .def_property_readonly(
          "found_center",
          [](const PyPrediction& s) -> py::object {
            return s.found ? py::object(py::make_tuple(s.found->center.x(), s.found->center.y())) : py::none();
          },
          "Where the finder found the object (u, v, left image pixels); None when a centre or box was given")
      .def_property_readonly(
          "score",
          [](const PyPrediction& s) -> py::object {
            return s.found ? py::object(py::float_(s.found->score)) : py::none();
          },
          "The finder's peak there (1 at a trained object's centre); None when a centre or box was given")
      .def("__repr__", [](const PyPrediction& s) {
        return "<keypose.Prediction of " + std::to_string(s.p.keypoints.size()) + " keypoints" +
               (s.p.pose ? ", with pose" : "") + ">";
      });

  py::class_<PyPredictor>(m, "Predictor", "A trained model (a keypose train folder) on a Vulkan device")
      .def(py::init([](const std::filesystem::path& model_dir, const py::object& device,
                       const std::optional<std::filesystem::path>& cad, bool mirror_average, bool check_familiarity,
                       bool rgb) {
             PyPredictor p;
             p.model_dir = model_dir;
             p.rgb = rgb;
             // An index (0 or "0") or a name part, as `keypose devices` lists them.
             if (!device.is_none() && !py::isinstance<py::int_>(device) && !py::isinstance<py::str>(device))
               throw py::type_error("device: expected an index or a part of a device's name, got a " +
                                    py::str(device.get_type().attr("__name__")).cast<std::string>());
             PredictorOptions o{device.is_none() ? "" : py::str(device).cast<std::string>(), cad.value_or(""),
                                mirror_average, check_familiarity};
             const py::gil_scoped_release release;
             p.predictor = std::make_unique<Predictor>(model_dir, o);
             return p;
           }),
           py::arg("model_dir"), py::arg("device") = py::none(), py::arg("cad") = py::none(),
           py::arg("mirror_average") = false, py::arg("check_familiarity") = true, py::arg("rgb") = false,
           "Loads the checkpoint folder (model.json, model.safetensors) on a device (an index or a name part as "
           "keypose.devices() lists them; None: $KEYPOSE_DEVICE, else the first discrete GPU, else device 0). "
           "cad: the object's CAD keypoint file (.obj), for the 6D pose. mirror_average: test-time mirroring "
           "(twice the forward passes). rgb: images come in RGB order instead of OpenCV's BGR.")
      .def(
          "predict",
          [](PyPredictor& self, const py::object& left, const py::object& right, const tod::CameraModel& camera,
             const py::object& center, const py::object& box, const py::object& depth, double min_score) {
            std::vector<Pair> pairs;
            pairs.push_back(make_pair(self, left, right, camera, center, box, depth, ""));
            auto out = predict_pairs(self, pairs, min_score);
            return out.front() ? py::cast(std::move(*out.front())) : py::object(py::none());
          },
          py::arg("left"), py::arg("right"), py::arg("camera"), py::arg("center") = py::none(),
          py::arg("box") = py::none(), py::kw_only(), py::arg("depth") = py::none(), py::arg("min_score") = 0.5,
          "The keypoints of the object around center=(u, v) or in box=(x, y, w, h) (left image pixels) of a "
          "rectified stereo pair (HxWx3 uint8 arrays, BGR unless rgb=True) from `camera`. Without either the model's "
          "finder looks for it first (a model trained with loss_find); None when nothing scores min_score. depth: "
          "for the RGB-D baseline only, HxW float32 metres registered with the left image.")
      .def(
          "predict_batch",
          [](PyPredictor& self, const py::object& lefts, const py::object& rights, const py::object& cameras,
             const py::object& centers, const py::object& boxes, const py::object& depths, double min_score) {
            py::list l;
            for (const auto& item : py::iter(lefts)) l.append(item);
            const std::size_t n = l.size();
            const py::list r = per_pair(rights, n, "rights"),
                           c = per_pair(cameras, n, "cameras", py::type::of<tod::CameraModel>()),
                           ce = per_pair(centers, n, "centers"), b = per_pair(boxes, n, "boxes"),
                           d = per_pair(depths, n, "depths");
            std::vector<Pair> pairs;
            for (std::size_t i = 0; i < n; ++i) {
              if (!py::isinstance<tod::CameraModel>(c[i]))
                throw py::type_error("cameras[" + std::to_string(i) + "]: expected a keypose.Camera");
              pairs.push_back(make_pair(self, l[i], r[i], c[i].cast<tod::CameraModel>(), ce[i], b[i], d[i],
                                        "pair " + std::to_string(i) + ": "));
            }
            py::list out;
            for (auto& p : predict_pairs(self, pairs, min_score))
              out.append(p ? py::cast(std::move(*p)) : py::object(py::none()));
            return out;
          },
          py::arg("lefts"), py::arg("rights"), py::arg("cameras"), py::kw_only(), py::arg("centers") = py::none(),
          py::arg("boxes") = py::none(), py::arg("depths") = py::none(), py::arg("min_score") = 0.5,
          "Many pairs in one call: the crops at given centres in one forward pass (the same keypoints as one "
          "predict call each). cameras: one Camera for all or one per pair; centers, boxes, depths: None or one "
          "entry per pair (an entry None: that pair's object is found first).")
      .def(
          "find",
          [](PyPredictor& self, const py::object& left, const py::object& right, const tod::CameraModel& camera,
             bool all, double min_score, const py::object& depth) {
            Pair pair = make_pair(self, left, right, camera, py::none(), py::none(), depth, "");
            require_finder(self);
            const FindOptions options = find_options(all, min_score);
            PairFinding f;
            {
              const py::gil_scoped_release release;
              f = self.predictor->find(pair.request, options);
            }
            py::list out;
            for (std::size_t i = 0; i < f.predictions.size(); ++i)
              out.append(py::cast(PyPrediction{std::move(f.predictions[i]), f.search.found[i]}));
            return out;
          },
          py::arg("left"), py::arg("right"), py::arg("camera"), py::kw_only(), py::arg("all") = false,
          py::arg("min_score") = 0.5, py::arg("depth") = py::none(),
          "The objects the model's finder finds in the pair (the best one, or with all=True every one scoring "
          "min_score), each predicted at its found centre; an empty list when none is found.")
      .def_property_readonly(
          "num_keypoints", [](const PyPredictor& s) { return s.predictor->num_keypoints(); }, "Keypoints per object")
      .def_property_readonly(
          "device", [](const PyPredictor& s) { return s.predictor->device_name(); }, "The Vulkan device's name")
      .def_property_readonly(
          "can_find", [](const PyPredictor& s) { return s.predictor->can_find(); },
          "Whether the model finds objects itself (trained with loss_find): predict without center or box")
      .def_property_readonly(
          "network", [](const PyPredictor& s) { return std::string(network_name(s.predictor->spec())); },
          "'keypose', or 'densefusion' for the RGB-D baseline (which needs depth)")
      .def_property_readonly(
          "model_camera",
          [](const PyPredictor& s) {
            const auto& c = s.predictor->model_camera();
            return py::make_tuple(c.width, c.height, c.fx);
          },
          "The camera the network was trained for: width, height, fx (any camera's pairs are resized to it)")
      .def("__repr__", [](const PyPredictor& s) {
        return "<keypose.Predictor " + s.model_dir.string() + " on " + s.predictor->device_name() + ">";
      });
}

}  // namespace kp::py_module
