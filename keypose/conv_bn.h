// One layer of the project's networks: a convolution with its batch norm (none on output and
// point layers), and what a model lists of it: its trainable tensors and its state by name.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "engine/layers.h"

namespace kp {

struct ConvBn {
  std::string name;
  nn::Conv2d conv;
  std::optional<nn::BatchNorm2d> bn;
};

// One row of a network's layer table (keypose model).
struct LayerInfo {
  std::string name;
  Shape output;
  std::int64_t trainable = 0, non_trainable = 0;
};
// The layer's row: its output shape and its trainable and running-statistics counts.
LayerInfo layer_info(const ConvBn& layer, std::string name, const Shape& output);

// The kernel's initial weights times `factor` (head_init: small output weights at the start).
void scale_kernel(const ConvBn& layer, float factor);

// The kernel with `kernel_decay`, the bias and the batch norm's gamma and beta without.
void add_parameters(const ConvBn& layer, float kernel_decay, std::vector<Parameter>& out);
// Every tensor by name, the batch norm's running statistics included (what a checkpoint stores).
void add_state(const ConvBn& layer, std::vector<std::pair<std::string, Tensor>>& out);

}  // namespace kp
