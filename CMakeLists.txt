cmake_minimum_required(VERSION 3.25)
project(keypose VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
add_compile_options(-Wall -Wextra -Wno-missing-field-initializers)
# Position-independent code everywhere: the Python module (python/) is a shared object that links
# the same static libraries the tool does.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# Checked builds (scripts/test.sh --sanitize, scripts/fuzz.sh; in build-asan/, never the release
# build): AddressSanitizer and UndefinedBehaviorSanitizer on every target, undefined behaviour
# fatal. KEYPOSE_FUZZ (clang) adds libFuzzer's coverage and the fuzz targets of tests/fuzz.
option(KEYPOSE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(KEYPOSE_FUZZ "Build the libFuzzer targets (clang; turns KEYPOSE_SANITIZE on)" OFF)
if(KEYPOSE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "KEYPOSE_FUZZ needs clang (CXX=clang++), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  set(KEYPOSE_SANITIZE ON)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(KEYPOSE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(CompilerCache)
include(Shaders)
include(IncludeRoots)

find_package(Vulkan REQUIRED)
find_package(Threads REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# Data-parallel training over MPI (Open MPI from Debian: libopenmpi-dev), on when MPI is found;
# without it `keypose train` uses one device and refuses to run as an mpirun rank.
set(MPI_CXX_SKIP_MPICXX ON)  # the C API only, not the deprecated C++ bindings
find_package(MPI COMPONENTS CXX QUIET)
option(KEYPOSE_MPI "Data-parallel training over MPI (mpirun / srun)" ${MPI_CXX_FOUND})
if(KEYPOSE_MPI AND NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "KEYPOSE_MPI is on but no MPI was found: apt-get install libopenmpi-dev, or -DKEYPOSE_MPI=OFF")
endif()
message(STATUS "KeyPose: data-parallel training over MPI: ${KEYPOSE_MPI}")

add_subdirectory(core)
add_subdirectory(shaders)
add_subdirectory(engine)
add_subdirectory(tags)
add_subdirectory(keypose)
add_subdirectory(synth)
add_subdirectory(labeling)
add_subdirectory(apps)
add_subdirectory(python)
include(Install)
include(Package)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
