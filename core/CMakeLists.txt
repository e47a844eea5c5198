# The bottom layer (below the engine): errors, atomic file writes, JSON and YAML loading with
# file-and-line errors, the worker pool, the shared camera geometry. It depends on the standard
# library, Eigen, nlohmann-json and yaml-cpp only, so every module may use it.
find_package(yaml-cpp REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
add_library(keypose_core STATIC atomic_file.cpp file_set.cpp folder_lock.cpp geometry.cpp json_yaml.cpp parallel.cpp
                         unknown_keys.cpp)
kp_include_root(keypose_core core)
target_compile_definitions(keypose_core PUBLIC KEYPOSE_VERSION_STRING="${PROJECT_VERSION}")
target_link_libraries(keypose_core PUBLIC Threads::Threads nlohmann_json::nlohmann_json yaml-cpp Eigen3::Eigen)
