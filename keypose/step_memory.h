// How much device memory a training step needs, measured before training: a batch that does not
// fit fails at the start with the sizes, instead of steps or hours later (or, on lavapipe, where
// device memory is host memory, by the kernel's out-of-memory killer).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/context.h"
#include "keypose/data/config.h"
#include "keypose/model.h"

namespace kp {

struct StepMemory {
  std::uint64_t fixed_bytes = 0;       // weights, optimizer state, what does not grow with the batch
  std::uint64_t per_sample_bytes = 0;  // activations, gradients and targets of one sample
  std::uint64_t at(int batch) const { return fixed_bytes + per_sample_bytes * static_cast<std::uint64_t>(batch); }
};

// Runs one forward, loss and backward pass at batch 1 and at batch 2 on blank inputs and takes
// the device pool's peak of each; the model's batch-norm statistics are restored afterwards, so
// training continues exactly as without the measurement.
StepMemory measure_step_memory(Context& ctx, KeypointNetwork& model, const ModelSpec& spec, const TrainConfig& config,
                               const std::vector<std::vector<int>>& perms);

// Throws kp::Error with the need, the device's memory and the largest batch that fits, when
// `batch` needs more than `available_bytes`.
void check_batch_fits(const StepMemory& m, int batch, std::uint64_t available_bytes, const std::string& device);

}  // namespace kp
