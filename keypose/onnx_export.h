// The trained network as an ONNX model (opset 13), for ONNX runtimes (onnxruntime, TensorRT,
// OpenVINO): every fusion (early, mono, late) and both heads, in inference form (batch norm with
// its running statistics). Written with Debian's ONNX protobuf schema (libonnx-dev).
//
// Input  "images" [batch, 6, H, W]: the left then the right crop, RGB, as the model reads them
//        (keypose/data/batch.h write_input_planes: (pixel / 255 - mean) / std per channel,
//        kImageMean and kImageStd).
// Output "uvd"    [batch, K, 3]: per keypoint u, v, disparity normalised (keypose/model.h:
//        u_n = 2u/W - 1, v_n = 2v/H - 1 in crop pixels, d_n = d/W in model-camera pixels).
// Output "prob"   [batch, K, H, W]: the integral head's left-image probability maps (integral
//        head only).
// The metadata (metadata_props) names the crop size and offset, the keypoint count, the fusion,
// the head and the model camera, which a user needs to make the crops and read the outputs.
#pragma once

#include <filesystem>

#include "keypose/checkpoint.h"

namespace kp {

struct OnnxExportInfo {
  std::int64_t nodes = 0, initializers = 0, parameters = 0;  // what was written
};

// Throws kp::Error naming `out` if it cannot be written; writes atomically.
OnnxExportInfo export_onnx(const KeyPoseModel& model, const Checkpoint& info, const std::filesystem::path& out);

}  // namespace kp
