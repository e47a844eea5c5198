# `cpack -G DEB` in the build folder: two Debian packages from the install tree (cmake/Install.cmake)
#   keypose      the tool, the configs and the public sample; its library dependencies found by
#                dpkg-shlibdeps, plus a Vulkan driver (lavapipe where there is no GPU)
#   keypose-dev  the static libraries, headers and CMake package, with the -dev packages their
#                headers and link lines need
#   python3-keypose  the Python module (python/), for the Python it was built for, with NumPy
#                and its library dependencies (dpkg-shlibdeps); when the module is built
# The version is the project's (the top CMakeLists.txt).
set(CPACK_PACKAGE_NAME keypose)
set(CPACK_PACKAGE_VENDOR "KeyPose")
set(CPACK_PACKAGE_CONTACT "KeyPose maintainers <keypose@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "3D keypoints of transparent objects from stereo, on any Vulkan device")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL tool dev)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_TOOL_PACKAGE_NAME keypose)
set(CPACK_DEBIAN_TOOL_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_TOOL_PACKAGE_DEPENDS "mesa-vulkan-drivers | vulkan-icd")
set(CPACK_DEBIAN_DEV_PACKAGE_NAME keypose-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS
    "keypose (= ${PROJECT_VERSION}), libvulkan-dev, libeigen3-dev, libopencv-dev, libprotobuf-dev, libyaml-cpp-dev, nlohmann-json3-dev")
if(KEYPOSE_PYTHON)
  list(APPEND CPACK_COMPONENTS_ALL python)
  math(EXPR next_minor "${KEYPOSE_PYTHON_VERSION_MINOR} + 1")
  set(CPACK_DEBIAN_PYTHON_PACKAGE_NAME python3-keypose)
  set(CPACK_DEBIAN_PYTHON_PACKAGE_SECTION python)
  set(CPACK_DEBIAN_PYTHON_PACKAGE_SHLIBDEPS ON)
  set(CPACK_DEBIAN_PYTHON_PACKAGE_DEPENDS "python3 (>= 3.${KEYPOSE_PYTHON_VERSION_MINOR}), \
python3 (<< 3.${next_minor}), python3-numpy, mesa-vulkan-drivers | vulkan-icd")
  set(CPACK_COMPONENT_PYTHON_DESCRIPTION "KeyPose: the Python module (import keypose): prediction, the dataset, cameras")
endif()
set(CPACK_COMPONENT_TOOL_DESCRIPTION "KeyPose: label, train and run the KeyPose stereo keypoint network")
set(CPACK_COMPONENT_DEV_DESCRIPTION "KeyPose: the predictor library, its headers and CMake package")
include(CPack)
