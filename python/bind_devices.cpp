// keypose.devices(): the Vulkan devices as `keypose devices` lists them, and which one a
// Predictor without device= would take.
#include <pybind11/stl.h>

#include "core/error.h"
#include "engine/device_info.h"
#include "python/bindings.h"

namespace kp::py_module {

namespace {

struct PyDevice {
  DeviceInfo info;
  bool chosen = false;
};

}  // namespace

void bind_devices(py::module_& m) {
  py::class_<PyDevice>(m, "Device", "A Vulkan device and the limits that matter to KeyPose")
      .def_property_readonly("index", [](const PyDevice& d) { return d.info.index; })
      .def_property_readonly("name", [](const PyDevice& d) { return d.info.name; })
      .def_property_readonly(
          "type", [](const PyDevice& d) { return d.info.type; },
          "discrete GPU, integrated GPU, virtual GPU, CPU or other")
      .def_property_readonly("api_version", [](const PyDevice& d) { return d.info.api_version; })
      .def_property_readonly("driver", [](const PyDevice& d) { return d.info.driver; })
      .def_property_readonly("supported", [](const PyDevice& d) { return d.info.supported; })
      .def_property_readonly("unsupported_reason", [](const PyDevice& d) { return d.info.unsupported_reason; })
      .def_property_readonly(
          "memory_bytes", [](const PyDevice& d) { return d.info.device_local_bytes; }, "Device-local memory")
      .def_property_readonly("subgroup_size", [](const PyDevice& d) { return d.info.subgroup_size; })
      .def_property_readonly(
          "chosen", [](const PyDevice& d) { return d.chosen; }, "The device a Predictor without device= takes")
      .def("__repr__", [](const PyDevice& d) {
        return "<keypose.Device " + std::to_string(d.info.index) + ": " + d.info.name + " (" + d.info.type + ")" +
               (d.chosen ? ", chosen" : "") + ">";
      });
  m.def(
      "devices",
      []() {
        std::vector<DeviceInfo> list;
        {
          const py::gil_scoped_release release;
          list = list_devices();
        }
        const DeviceInfo* chosen = nullptr;
        try {
          chosen = &choose_device(list, "");
        } catch (const Error&) {}  // none usable: every entry says why (unsupported_reason)
        std::vector<PyDevice> out;
        for (const auto& d : list) out.push_back({d, chosen == &d});
        return out;
      },
      "The Vulkan devices this machine offers (lavapipe, Mesa's software Vulkan, where there is no GPU)");
}

}  // namespace kp::py_module
