# The Python module (`import keypose`): the predictor, the dataset and the cameras for Python
# programs, on pybind11 (Debian's pybind11-dev) with NumPy arrays in and out. Its own target that
# nothing else links (as keypose_onnx is for ONNX), built as the package folder
# <build>/python/keypose/ (PYTHONPATH=<build>/python) and installed into Debian's dist-packages.
#
# Debian's interpreter, the one python3-numpy and python3-pytest belong to, unless one is named:
# an earlier python3 on PATH (pyenv, a virtualenv) would build a module for a Python without them.
if(KEYPOSE_SANITIZE)
  # An ASan-instrumented extension does not load into Debian's uninstrumented interpreter.
  message(STATUS "KeyPose: Python module: off in the checked build")
  return()
endif()
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the keypose module is built for")
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
if(Python3_FOUND)
  find_package(pybind11 2.10 CONFIG)
endif()
if(NOT pybind11_FOUND)
  message(STATUS "KeyPose: Python module: off (needs python3-dev and pybind11-dev)")
  return()
endif()
message(STATUS "KeyPose: Python module: on, for ${Python3_EXECUTABLE} (${Python3_VERSION})")

set(KEYPOSE_PYTHON_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/keypose)
pybind11_add_module(keypose_python MODULE
  module.cpp
  bind_data.cpp
  bind_devices.cpp
  bind_predictor.cpp
  numpy_arrays.cpp
)
set_target_properties(keypose_python PROPERTIES OUTPUT_NAME _keypose LIBRARY_OUTPUT_DIRECTORY ${KEYPOSE_PYTHON_PACKAGE_DIR})
kp_include_root(keypose_python python)
target_link_libraries(keypose_python PRIVATE keypose_model)
target_compile_definitions(keypose_python PRIVATE KEYPOSE_VERSION="${PROJECT_VERSION}")

# The pure-Python half of the package beside the extension, so that the build tree imports as an
# installed prefix does.
set(KEYPOSE_PYTHON_FILES __init__.py __init__.pyi py.typed)
foreach(f IN LISTS KEYPOSE_PYTHON_FILES)
  configure_file(keypose/${f} ${KEYPOSE_PYTHON_PACKAGE_DIR}/${f} COPYONLY)
endforeach()

# Where Debian's Python looks for packages of the system (/usr/lib/python3/dist-packages); under
# another prefix, PYTHONPATH=<prefix>/lib/python3/dist-packages (README, "From Python").
set(KEYPOSE_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING "Install folder of the keypose Python package")
install(TARGETS keypose_python LIBRARY DESTINATION ${KEYPOSE_PYTHON_INSTALL_DIR}/keypose COMPONENT python)
list(TRANSFORM KEYPOSE_PYTHON_FILES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/keypose/)
install(FILES ${KEYPOSE_PYTHON_FILES} DESTINATION ${KEYPOSE_PYTHON_INSTALL_DIR}/keypose COMPONENT python)
set(KEYPOSE_PYTHON ON PARENT_SCOPE)
set(KEYPOSE_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} PARENT_SCOPE)
set(KEYPOSE_PYTHON_VERSION_MINOR ${Python3_VERSION_MINOR} PARENT_SCOPE)
