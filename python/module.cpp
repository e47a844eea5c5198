// `import keypose`: the module's entry point. kp::Error (a bad file, a model that does not fit,
// no such device) becomes keypose.Error with the tool's message; wrong arguments raise TypeError
// or ValueError.
#include "core/error.h"
#include "python/bindings.h"

namespace py = pybind11;

PYBIND11_MODULE(_keypose, m) {
  m.doc() = "KeyPose: 3D keypoints of transparent objects from stereo, on any Vulkan device";
  m.attr("__version__") = KEYPOSE_VERSION;
  auto& error = py::register_exception<kp::Error>(m, "Error", PyExc_RuntimeError);
  error.attr("__doc__") = "A bad file, a model that does not fit, no such device: the tool's message";
  kp::py_module::bind_data(m);
  kp::py_module::bind_devices(m);
  kp::py_module::bind_predictor(m);
}
