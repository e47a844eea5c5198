// The parts of the keypose Python module, each binding one side of the library (module.cpp
// puts them together).
#pragma once

#include <pybind11/pybind11.h>

namespace kp::py_module {

namespace py = pybind11;

void bind_data(py::module_& m);       // Camera, View, Frame, Sequence, Dataset, read_sequence, read_dataset
void bind_devices(py::module_& m);    // Device, devices()
void bind_predictor(py::module_& m);  // Predictor, Prediction

}  // namespace kp::py_module
