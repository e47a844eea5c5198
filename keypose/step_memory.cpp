#include "keypose/step_memory.h"

#include <cstdio>

#include "core/error.h"
#include "keypose/batch_tensors.h"
#include "keypose/loss.h"

namespace kp {

namespace {

// A batch of n blank samples with the model's crop size: the shapes are all a step's memory depends on.
tod::HostBatch blank_batch(int n, const ModelSpec& spec) {
  tod::HostBatch b;
  b.size = n;
  b.num_kp = spec.num_kp;
  b.height = spec.crop_height;
  b.width = spec.crop_width;
  const std::size_t un = static_cast<std::size_t>(n), k = static_cast<std::size_t>(spec.num_kp);
  const std::size_t v = tod::kProjViews;
  b.images.assign(un * 6 * static_cast<std::size_t>(spec.crop_height) * static_cast<std::size_t>(spec.crop_width),
                  0.0f);
  b.uvd.assign(un * k * 3, 1.0f);
  b.visible.assign(un * k, 1.0f);
  auto identities = [](std::size_t count) {
    std::vector<float> m(count * 16, 0.0f);
    for (std::size_t i = 0; i < count; ++i)
      for (int d = 0; d < 4; ++d) m[i * 16 + static_cast<std::size_t>(d) * 5] = 1.0f;
    return m;
  };
  b.crop_to_camera = identities(un);
  b.to_world = identities(un);
  b.proj = identities(un * v);
  b.proj_valid.assign(un * v, 0.0f);
  b.proj_uv.assign(un * v * k * 2, 0.0f);
  b.proj_visible.assign(un * v * k, 0.0f);
  b.crop_origin.assign(un * 3, 0.0f);
  b.sources.assign(un, "blank");
  if (spec.find_mask) b.mask.assign(un * static_cast<std::size_t>(spec.crop_height * spec.crop_width), 0.0f);
  if (spec.densefusion) {  // points a metre in front of the camera, at the crop's first pixel
    b.num_points = spec.num_points;
    const std::size_t p = static_cast<std::size_t>(spec.num_points);
    for (std::size_t s = 0; s < un; ++s)
      tod::append_points(b, std::vector<Eigen::Vector3f>(p, Eigen::Vector3f(0, 0, 1)), std::vector<int>(p, 0));
  }
  return b;
}

std::uint64_t peak_of_step(Context& ctx, KeypointNetwork& model, const ModelSpec& spec, const TrainConfig& config,
                           const std::vector<std::vector<int>>& perms, int n) {
  ctx.reset_peak_memory();
  {
    const tod::HostBatch batch = blank_batch(n, spec);
    Tape tape;
    const BatchTensors t = upload_batch(ctx, batch);
    const LossTargets targets = loss_targets(ctx, batch, spec, perms, config.model.loss_disparity);
    const auto out = model.forward(tape, t.input(), true);
    const Loss loss = keypose_loss(tape, out, targets, loss_weights(config.model, 0));
    tape.backward(loss.total);
    (void)loss.total->value.download();  // runs the step
  }
  return ctx.memory_stats().peak;
}

std::string mib(std::uint64_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f MiB", static_cast<double>(bytes) / (1024.0 * 1024.0));
  return text;
}

}  // namespace

StepMemory measure_step_memory(Context& ctx, KeypointNetwork& model, const ModelSpec& spec, const TrainConfig& config,
                               const std::vector<std::vector<int>>& perms) {
  // Training-mode batch norm updates the running statistics: keep them and put them back.
  std::vector<std::pair<Tensor, std::vector<float>>> saved;
  for (const auto& [name, t] : model.state()) saved.emplace_back(t, t.download());
  const std::uint64_t one = peak_of_step(ctx, model, spec, config, perms, 1);
  const std::uint64_t two = peak_of_step(ctx, model, spec, config, perms, 2);
  for (const auto& [t, values] : saved) t.upload(values);
  StepMemory m;
  m.per_sample_bytes = two > one ? two - one : 0;
  m.fixed_bytes = one > m.per_sample_bytes ? one - m.per_sample_bytes : 0;
  return m;
}

void check_batch_fits(const StepMemory& m, int batch, std::uint64_t available_bytes, const std::string& device) {
  if (available_bytes == 0 || m.at(batch) <= available_bytes) return;
  const std::uint64_t room = available_bytes > m.fixed_bytes ? available_bytes - m.fixed_bytes : 0;
  const std::uint64_t fits = m.per_sample_bytes > 0 ? room / m.per_sample_bytes : 0;
  throw Error(detail::concat("batch ", batch, " needs about ", mib(m.at(batch)), " of device memory (",
                             mib(m.per_sample_bytes), " per sample and ", mib(m.fixed_bytes), " for the model), ",
                             device, " has ", mib(available_bytes),
                             fits > 0 ? detail::concat("; use a batch of at most ", fits, " (batch_size)")
                                      : std::string("; not even one sample fits: use a smaller model or crop"),
                             ", or a device with more memory"));
}

}  // namespace kp
