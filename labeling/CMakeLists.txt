# Multi-view labeling: tag detection, board poses, view selection, clicks, triangulation,
# propagation, the Monte Carlo study, depth warping, the labeling session. On core, tags and
# keypose_data; never the engine.
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d rgbd)
add_library(keypose_labeling STATIC
  bop_export.cpp
  clicks.cpp
  detect.cpp
  label_session.cpp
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

# The labeling page's server (cpp-httplib) with the page's files compiled in: its own library so
# that only the tool links an HTTP server.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
set(web_files ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html ${CMAKE_CURRENT_SOURCE_DIR}/web/page.css
              ${CMAKE_CURRENT_SOURCE_DIR}/web/page.js)
set(web_cpp ${CMAKE_CURRENT_BINARY_DIR}/web_files.cpp)
add_custom_command(
  OUTPUT ${web_cpp}
  COMMAND ${CMAKE_COMMAND} -DOUT=${web_cpp} -DHEADER=labeling/web_page.h -DTYPE=kp::label::WebFile
          -DTABLE=kp::label::kWebFiles -DBASE=${CMAKE_CURRENT_SOURCE_DIR}/web "-DFILES=${web_files}"
          -P ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  DEPENDS ${web_files} ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  COMMENT "Embedding the labeling page"
  VERBATIM)
add_library(keypose_label_server STATIC label_server.cpp ${web_cpp})
target_link_libraries(keypose_label_server PUBLIC keypose_labeling PRIVATE PkgConfig::HTTPLIB)
