# KeyPose itself: keypose_data (TOD messages, dataset, geometry, crops, augmentation, loader,
# configs; on core and tags, never the engine, so labeling and synth can use it) and keypose_model
# (the network, losses, training, evaluation, prediction on the engine).
find_package(Protobuf REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)

# keypose/proto/tod.proto -> <build>/keypose/proto/tod.pb.{h,cc}, included as "keypose/proto/tod.pb.h".
set(KEYPOSE_PROTO_OUT ${PROJECT_BINARY_DIR}/keypose/proto)
file(MAKE_DIRECTORY ${KEYPOSE_PROTO_OUT})
add_custom_command(
  OUTPUT ${KEYPOSE_PROTO_OUT}/tod.pb.h ${KEYPOSE_PROTO_OUT}/tod.pb.cc
  COMMAND protobuf::protoc --proto_path=${PROJECT_SOURCE_DIR} --cpp_out=${PROJECT_BINARY_DIR}
          ${PROJECT_SOURCE_DIR}/keypose/proto/tod.proto
  DEPENDS ${PROJECT_SOURCE_DIR}/keypose/proto/tod.proto
  COMMENT "protoc keypose/proto/tod.proto"
  VERBATIM)

add_library(keypose_data STATIC
  ${KEYPOSE_PROTO_OUT}/tod.pb.cc
  data/augment.cpp
  data/batch.cpp
  data/cad.cpp
  data/config.cpp
  data/crop.cpp
  data/depth_io.cpp
  data/frame_cache.cpp
  data/frame_ids.cpp
  data/geometry.cpp
  data/image_io.cpp
  data/loader.cpp
  data/model_camera.cpp
  data/sample.cpp
  data/split.cpp
  data/targets.cpp
  data/tod_io.cpp
)
kp_include_root(keypose_data keypose/data GENERATED keypose/proto)
target_include_directories(keypose_data PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(keypose_data PUBLIC keypose_core protobuf::libprotobuf ${OpenCV_LIBS} Eigen3::Eigen yaml-cpp nlohmann_json::nlohmann_json Threads::Threads)
target_compile_options(keypose_data PRIVATE -Wno-deprecated-declarations)

# The model side: data on the engine (the KeyPose network and training build on this).
add_library(keypose_model STATIC batch_tensors.cpp checkpoint.cpp conv_bn.cpp densefusion.cpp evaluate.cpp evaluate_find.cpp evaluate_symmetric.cpp find.cpp familiarity.cpp familiarity_frames.cpp loss.cpp model.cpp network.cpp predict.cpp predictor.cpp safetensors.cpp
            step_memory.cpp trainer.cpp)
kp_include_root(keypose_model keypose)
target_link_libraries(keypose_model PUBLIC keypose_data keypose_engine nlohmann_json::nlohmann_json)

# ONNX export (keypose export-onnx) on Debian's compiled ONNX schema (libonnx-dev): a library of
# its own, so that the predictor package does not carry the ONNX dependency.
find_package(ONNX REQUIRED)
add_library(keypose_onnx STATIC onnx_export.cpp)
target_link_libraries(keypose_onnx PUBLIC keypose_model PRIVATE onnx_proto protobuf::libprotobuf)
