#include "keypose/conv_bn.h"

namespace kp {

void add_parameters(const ConvBn& l, float decay, std::vector<Parameter>& out) {
  out.push_back({l.conv.weight, decay});
  if (l.conv.bias) out.push_back({l.conv.bias, 0});
  if (l.bn) {
    if (l.bn->gamma) out.push_back({l.bn->gamma, 0});
    out.push_back({l.bn->beta, 0});
  }
}

void add_state(const ConvBn& l, std::vector<std::pair<std::string, Tensor>>& out) {
  out.emplace_back(l.conv.weight->name, l.conv.weight->value);
  if (l.conv.bias) out.emplace_back(l.conv.bias->name, l.conv.bias->value);
  if (l.bn) {
    if (l.bn->gamma) out.emplace_back(l.bn->gamma->name, l.bn->gamma->value);
    out.emplace_back(l.bn->beta->name, l.bn->beta->value);
    out.emplace_back(l.name + ".bn.running_mean", l.bn->state.running_mean);
    out.emplace_back(l.name + ".bn.running_var", l.bn->state.running_var);
  }
}

LayerInfo layer_info(const ConvBn& l, std::string name, const Shape& output) {
  LayerInfo r{std::move(name), output, l.conv.weight->value.numel(), 0};
  if (l.conv.bias) r.trainable += l.conv.bias->value.numel();
  if (l.bn) {
    r.trainable += l.bn->beta->value.numel() + (l.bn->gamma ? l.bn->gamma->value.numel() : 0);
    r.non_trainable += 2 * l.bn->beta->value.numel();
  }
  return r;
}

void scale_kernel(const ConvBn& l, float factor) {
  std::vector<float> w = l.conv.weight->value.download();
  for (auto& v : w) v *= factor;
  l.conv.weight->value.upload(w);
}

}  // namespace kp
