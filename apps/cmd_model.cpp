// keypose model: the network a config builds, layer by layer (name, output shape, parameters),
// with trainable and non-trainable totals.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "apps/commands.h"
#include "apps/config_file.h"
#include "keypose/model.h"

namespace kp::app {

void add_model_command(CLI::App& app, const GlobalOptions& global) {
  struct Options {
    std::string config;
    int num_kp = 2;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = app.add_subcommand("model", "The layer table of the network a config builds");
  cmd->add_option("--config", o->config, "Training config YAML")->required()->check(CLI::ExistingFile);
  cmd->add_option("--num-kp", o->num_kp, "Keypoints per object")->check(CLI::Range(1, 64));
  cmd->add_flag("--json", o->json, "Print JSON");
  cmd->callback([o, &global] {
    const LoadedConfig cfg = read_config(o->config, global);
    Context ctx({global.device});
    const ModelSpec spec = model_spec(cfg.config, o->num_kp);
    const auto rows = make_network(ctx, spec, 1)->summary(1);
    std::int64_t trainable = 0, frozen = 0;
    for (const auto& r : rows) {
      trainable += r.trainable;
      frozen += r.non_trainable;
    }
    if (o->json) {
      nlohmann::json j{{"network", network_name(spec)},
                       {"fusion", fusion_name(spec.fusion)},
                       {"head", spec.regression ? "regression" : "integral"},
                       {"dilations", spec.dilations},
                       {"channels", spec.channels},
                       {"head_channels", spec.head_channels},
                       {"num_kp", spec.num_kp},
                       {"crop_width", spec.crop_width},
                       {"crop_height", spec.crop_height},
                       {"crop_offset", spec.crop_offset},
                       {"bn_momentum", spec.bn_momentum},
                       {"bn_eps", spec.bn_eps},
                       {"bn_scale", spec.bn_scale},
                       {"batch_size", cfg.config.batch_size},
                       {"trainable", trainable},
                       {"non_trainable", frozen}};
      for (const auto& r : rows)
        j["layers"].push_back({{"name", r.name},
                               {"output", std::vector<std::int64_t>(r.output.dims().begin(), r.output.dims().end())},
                               {"trainable", r.trainable},
                               {"non_trainable", r.non_trainable}});
      std::printf("%s\n", j.dump(2).c_str());
      return;
    }
    std::printf("KeyPose, %s fusion, %s head, %d keypoints, %d channels, %zu trunk layers (dilations",
                fusion_name(spec.fusion), spec.regression ? "regression" : "integral", spec.num_kp, spec.channels,
                spec.dilations.size());
    for (int d : spec.dilations) std::printf(" %d", d);
    std::printf(")\n\n%-34s %-22s %12s %12s\n", "layer", "output", "trainable", "non-train.");
    for (const auto& r : rows)
      std::printf("%-34s %-22s %12lld %12lld\n", r.name.c_str(), r.output.str().c_str(),
                  static_cast<long long>(r.trainable), static_cast<long long>(r.non_trainable));
    std::printf("\ntotal: %lld trainable, %lld non-trainable (batch-norm running statistics), %lld in all\n",
                static_cast<long long>(trainable), static_cast<long long>(frozen),
                static_cast<long long>(trainable + frozen));
  });
}

}  // namespace kp::app
