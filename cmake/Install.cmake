# cmake --install: the `keypose` tool, the libraries a program needs to run a trained model
# (core, engine with its embedded shaders, data, model), their headers under one root
# (include/keypose: "keypose/predictor.h", "engine/tensor.h", ...) and a CMake package, so that
# another project writes
#   find_package(KeyPose REQUIRED)
#   target_link_libraries(app PRIVATE KeyPose::predict)
# (examples/predict_pair). `cpack -G DEB` in the build folder turns the same tree into a Debian
# package (cmake/Package.cmake).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# KeyPose::predict: the predictor API (keypose/predictor.h) and everything below it.
add_library(keypose_predict INTERFACE)
target_link_libraries(keypose_predict INTERFACE keypose_model)
add_library(KeyPose::predict ALIAS keypose_predict)
set_target_properties(keypose_core PROPERTIES EXPORT_NAME core)
set_target_properties(keypose_shaders PROPERTIES EXPORT_NAME shaders)
set_target_properties(keypose_engine PROPERTIES EXPORT_NAME engine)
set_target_properties(keypose_data PROPERTIES EXPORT_NAME data)
set_target_properties(keypose_model PROPERTIES EXPORT_NAME model)
set_target_properties(keypose_predict PROPERTIES EXPORT_NAME predict)

set(KEYPOSE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/KeyPose)
install(TARGETS keypose RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tool)
install(TARGETS keypose_core keypose_shaders keypose_engine keypose_data keypose_model keypose_predict
        EXPORT KeyPoseTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
foreach(folder core engine engine/ops keypose keypose/data)  # not engine/ref: the tests' CPU references
  file(GLOB headers ${PROJECT_SOURCE_DIR}/${folder}/*.h)
  install(FILES ${headers} DESTINATION include/keypose/${folder} COMPONENT dev)
endforeach()
install(FILES ${PROJECT_BINARY_DIR}/keypose/proto/tod.pb.h DESTINATION include/keypose/keypose/proto COMPONENT dev)
# The configs the tool's commands default to and the public sample its demo and benchmarks read.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/keypose/configs COMPONENT tool)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/tests/data/tod_sample/ DESTINATION ${CMAKE_INSTALL_DATADIR}/keypose/tod_sample
        COMPONENT tool)

install(EXPORT KeyPoseTargets NAMESPACE KeyPose:: DESTINATION ${KEYPOSE_CMAKE_DIR} COMPONENT dev)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/KeyPoseConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/KeyPoseConfig.cmake INSTALL_DESTINATION ${KEYPOSE_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/KeyPoseConfigVersion.cmake VERSION ${PROJECT_VERSION}
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/KeyPoseConfig.cmake ${PROJECT_BINARY_DIR}/KeyPoseConfigVersion.cmake
        DESTINATION ${KEYPOSE_CMAKE_DIR} COMPONENT dev)
