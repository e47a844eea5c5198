#include "keypose/network.h"

#include "keypose/densefusion.h"
#include "keypose/model.h"

namespace kp {

std::vector<Parameter> KeypointNetwork::parameters(float decay) const {
  std::vector<Parameter> p;
  for (const ConvBn* l : layers()) add_parameters(*l, decay, p);
  return p;
}

std::vector<std::pair<std::string, Tensor>> KeypointNetwork::state() const {
  std::vector<std::pair<std::string, Tensor>> s;
  for (const ConvBn* l : layers()) add_state(*l, s);
  return s;
}

std::unique_ptr<KeypointNetwork> make_network(Context& ctx, const ModelSpec& spec, std::uint64_t seed) {
  if (spec.densefusion) return std::make_unique<DenseFusionModel>(ctx, spec, seed);
  return std::make_unique<KeyPoseModel>(ctx, spec, seed);
}

}  // namespace kp
