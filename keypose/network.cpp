#include "keypose/network.h"

#include "keypose/densefusion.h"
#include "keypose/model.h"

namespace kp {

std::unique_ptr<KeypointNetwork> make_network(Context& ctx, const ModelSpec& spec, std::uint64_t seed) {
  if (spec.densefusion) return std::make_unique<DenseFusionModel>(ctx, spec, seed);
  return std::make_unique<KeyPoseModel>(ctx, spec, seed);
}

}  // namespace kp
