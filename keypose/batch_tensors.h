// A host batch (keypose/data/batch.h) as engine tensors on a device.
#pragma once

#include <optional>
#include "engine/context.h"
#include "engine/tensor.h"

#include "keypose/data/batch.h"
#include "keypose/densefusion.h"

namespace kp {

struct BatchTensors {
  Tensor images;                      // [n, 6, h, w]
  Tensor uvd;                         // [n, K, 3]
  Tensor visible;                     // [n, K]
  Tensor crop_to_camera;              // [n, 4, 4]
  Tensor to_world;                    // [n, 4, 4]
  Tensor proj;                        // [n, 5, 4, 4]
  Tensor proj_valid;                  // [n, 5]
  Tensor proj_uv;                     // [n, 5, K, 2]
  Tensor proj_visible;                // [n, 5, K]
  std::optional<PointInputs> points;  // when the batch has depth points (a network that reads depth)

  NetworkInput input() const { return network_input(make_var(images), points); }
};

// Uploads are recorded on the context's stream, so they join the step's one submit.
BatchTensors upload_batch(Context& ctx, const tod::HostBatch& batch);

}  // namespace kp
