# Multi-view labeling: tag detection, board poses, view selection, clicks, triangulation,
# propagation, the Monte Carlo study, depth warping. On core, tags and keypose_data; never the engine.
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d highgui rgbd)
add_library(keypose_labeling STATIC
  annotate.cpp
  clicks.cpp
  detect.cpp
  monte_carlo.cpp
  propagate.cpp
  scan_input.cpp
  select.cpp
  triangulate.cpp
  warp_depth.cpp
)
kp_include_root(keypose_labeling labeling)
target_link_libraries(keypose_labeling PUBLIC keypose_data keypose_tags Ceres::ceres ${OpenCV_LIBS}
                                              nlohmann_json::nlohmann_json)
