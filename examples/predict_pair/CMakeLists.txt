# A program of your own on the installed KeyPose package (cmake --install, or the keypose-dev
# Debian package):
#   cmake -S examples/predict_pair -B build-example -DCMAKE_PREFIX_PATH=<prefix>
#   cmake --build build-example && build-example/predict_pair MODEL LEFT RIGHT CAMERA U V [CAD]
cmake_minimum_required(VERSION 3.25)
project(predict_pair LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(KeyPose 0.1 REQUIRED)
add_executable(predict_pair predict_pair.cpp)
target_link_libraries(predict_pair PRIVATE KeyPose::predict)
