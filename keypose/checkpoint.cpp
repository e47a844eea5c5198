#include "keypose/checkpoint.h"

#include <charconv>
#include <cmath>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/file_set.h"
#include "core/json_yaml.h"
#include "keypose/safetensors.h"

namespace kp {

namespace fs = std::filesystem;

namespace {

constexpr int kFormatVersion = 1;

nlohmann::json spec_json(const ModelSpec& s) {
  return {{"num_kp", s.num_kp},
          {"channels", s.channels},
          {"dilations", s.dilations},
          {"regression", s.regression},
          {"fusion", fusion_name(s.fusion)},
          {"bn_momentum", s.bn_momentum},
          {"bn_eps", s.bn_eps},
          {"bn_scale", s.bn_scale},
          {"crop", {s.crop_width, s.crop_height, s.crop_offset}},
          {"head_channels", s.head_channels},
          {"find_head", s.find_head},
          {"find_mask", s.find_mask},
          {"network", network_name(s)},
          {"num_points", s.num_points},
          {"global_features", s.global_features}};
}

ModelSpec spec_from(const nlohmann::json& j, const std::string& where) {
  ModelSpec s;
  s.num_kp = static_cast<int>(json_int(j, "num_kp", where, 1, 1024));
  s.channels = static_cast<int>(json_int(j, "channels", where, 1, 4096));
  s.dilations = json_ints(j, "dilations", where, 1, 1024);
  s.regression = j.at("regression");
  const std::string f = j.at("fusion");
  s.fusion = f == "late" ? Fusion::late : f == "mono" ? Fusion::mono : Fusion::early;
  s.bn_momentum = j.at("bn_momentum");
  s.bn_eps = j.at("bn_eps");
  s.bn_scale = j.at("bn_scale");
  const auto crop = json_ints(j, "crop", where, 0, 1 << 16);
  KP_REQUIRE(crop.size() == 3, where, ": 'crop' needs width, height and offset");
  s.crop_width = crop.at(0);
  s.crop_height = crop.at(1);
  s.crop_offset = crop.at(2);
  s.head_channels = static_cast<int>(json_int(j, "head_channels", where, 1, 4096));
  if (j.contains("find_head")) {  // checkpoints from before the finder have none
    KP_REQUIRE(j["find_head"].is_boolean(), where, ": 'find_head' must be true or false");
    s.find_head = j["find_head"];
  }
  if (j.contains("find_mask")) {  // nor those from before the mask target
    KP_REQUIRE(j["find_mask"].is_boolean(), where, ": 'find_mask' must be true or false");
    s.find_mask = j["find_mask"];
    KP_REQUIRE(!s.find_mask || s.find_head, where, ": 'find_mask' without 'find_head'");
  }
  if (j.contains("network")) {  // checkpoints from before the RGB-D baseline are KeyPose's
    KP_REQUIRE(j["network"] == "keypose" || j["network"] == "densefusion", where,
               ": 'network' must be keypose or densefusion");
    s.densefusion = j["network"] == "densefusion";
    s.num_points = static_cast<int>(json_int(j, "num_points", where, 1, 20000));
    s.global_features = static_cast<int>(json_int(j, "global_features", where, 32, 1 << 16));
    KP_REQUIRE(s.global_features % 32 == 0, where, ": 'global_features' must be a multiple of 32");
  }
  return s;
}

NamedArray host(const Tensor& t) {
  NamedArray a;
  a.shape.assign(t.shape().dims().begin(), t.shape().dims().end());
  a.data = t.download();
  return a;
}

// Copies `stored` into `t` after checking the shape; names the checkpoint and tensor on mismatch.
void restore(const SafetensorsFile& f, const std::string& name, const Tensor& t, const fs::path& file) {
  auto it = f.tensors.find(name);
  KP_REQUIRE(it != f.tensors.end(), file.string(), ": no tensor '", name,
             "'; the checkpoint was made with another model configuration");
  const std::vector<std::int64_t> want(t.shape().dims().begin(), t.shape().dims().end());
  KP_REQUIRE(it->second.shape == want, file.string(), ": tensor '", name, "' has shape ", Shape(it->second.shape).str(),
             ", this model needs ", t.shape().str(), "; the checkpoint was made with another model configuration");
  t.upload(it->second.data);
}

}  // namespace

void save_checkpoint(const fs::path& dir, const KeypointNetwork& model, const Adam* adam, const Checkpoint& info,
                     const std::map<std::string, std::string>& extra_files) {
  SafetensorsFile weights;
  for (const auto& [name, t] : model.state()) {
    weights.tensors[name] = host(t);
    // A diverged model is not a checkpoint: refuse it and keep the one on disk.
    for (float v : weights.tensors[name].data)
      KP_REQUIRE(std::isfinite(v), dir.string(), ": not writing a checkpoint at step ", info.step, ": tensor '", name,
                 "' holds ", v, " (the training diverged; the checkpoint on disk is the last good one)");
  }
  weights.metadata = {{"format", "keypose"}, {"step", std::to_string(info.step)}};
  // One unit: a kill at any moment leaves the previous checkpoint or this one, never a mix.
  FileSetWriter set(dir);
  set.add("model.safetensors",
          [&](std::ostream& out) { write_safetensors(out, weights, (dir / "model.safetensors").string()); });
  if (adam) {
    SafetensorsFile opt;
    const auto& params = adam->params();
    for (std::size_t i = 0; i < params.size(); ++i) {
      opt.tensors["m." + params[i].var->name] = host(adam->first_moments()[i]);
      opt.tensors["v." + params[i].var->name] = host(adam->second_moments()[i]);
    }
    opt.metadata = {{"adam_steps", std::to_string(adam->steps())}};
    set.add("optimizer.safetensors",
            [&](std::ostream& out) { write_safetensors(out, opt, (dir / "optimizer.safetensors").string()); });
  }
  nlohmann::json j{{"format", "keypose-checkpoint"},
                   {"version", kFormatVersion},
                   {"step", info.step},
                   {"spec", spec_json(info.spec)},
                   {"model_camera",
                    {{"width", info.config.model_camera.width},
                     {"height", info.config.model_camera.height},
                     {"fx", info.config.model_camera.fx}}},
                   {"config_yaml", to_yaml(info.config)},
                   {"weights", "model.safetensors"}};
  set.add("model.json", [&](std::ostream& out) { out << j.dump(2) << "\n"; });
  for (const auto& file : extra_files) set.add(file.first, [&](std::ostream& out) { out << file.second; });
  set.commit();
}

fs::path checkpoint_file(const fs::path& dir, const std::string& name) { return file_set::current(dir, name); }

Checkpoint read_checkpoint_info(const fs::path& dir) {
  const fs::path file = checkpoint_file(dir, "model.json");
  KP_REQUIRE(fs::exists(file), file.string(), ": missing; is ", dir.string(),
             " a model folder written by keypose train?");
  const nlohmann::json j = read_json_file(file, "the checkpoint's model.json");
  try {
    KP_REQUIRE(j.at("format") == "keypose-checkpoint", file.string(), ": not a keypose checkpoint");
    const std::int64_t version = json_int(j, "version", file.string(), 1, INT32_MAX);
    KP_REQUIRE(version <= kFormatVersion, file.string(), ": checkpoint format version ", version,
               " is newer than this build understands (", kFormatVersion, ")");
    Checkpoint c;
    c.step = json_int(j, "step", file.string(), 0, INT64_MAX);
    c.spec = spec_from(j.at("spec"), file.string() + " spec");
    c.config = parse_config(j.at("config_yaml").get<std::string>(), file.string(), dir).config;
    return c;
  } catch (const nlohmann::json::exception& e) {
    throw Error(detail::concat(file.string(), ": corrupt model description (", e.what(), ")"));
  }
}

void load_weights(const fs::path& dir, KeypointNetwork& model) {
  const fs::path file = checkpoint_file(dir, "model.safetensors");
  const SafetensorsFile f = read_safetensors(file);
  const auto state = model.state();
  for (const auto& [name, t] : state) restore(f, name, t, file);
  KP_REQUIRE(f.tensors.size() == state.size(), file.string(), ": holds ", f.tensors.size(), " tensors, this model has ",
             state.size(), "; the checkpoint was made with another model configuration");
}

void load_optimizer(const fs::path& dir, const KeypointNetwork&, Adam& adam) {
  const fs::path file = checkpoint_file(dir, "optimizer.safetensors");
  const SafetensorsFile f = read_safetensors(file);
  const auto& params = adam.params();
  for (std::size_t i = 0; i < params.size(); ++i) {
    restore(f, "m." + params[i].var->name, adam.first_moments()[i], file);
    restore(f, "v." + params[i].var->name, adam.second_moments()[i], file);
  }
  auto it = f.metadata.find("adam_steps");
  KP_REQUIRE(it != f.metadata.end(), file.string(), ": no adam_steps in the metadata");
  std::int64_t steps = -1;
  const auto [end, err] = std::from_chars(it->second.data(), it->second.data() + it->second.size(), steps);
  KP_REQUIRE(err == std::errc() && end == it->second.data() + it->second.size() && steps >= 0, file.string(),
             ": adam_steps '", it->second, "' is not a step count");
  adam.set_steps(steps);
}

LoadedModel load_model(Context& ctx, const fs::path& dir) {
  LoadedModel m;
  m.info = read_checkpoint_info(dir);
  m.model = make_network(ctx, m.info.spec, 1);
  load_weights(dir, *m.model);
  return m;
}

KeyPoseModel& keypose_network(KeypointNetwork& model, const std::string& what) {
  auto* k = dynamic_cast<KeyPoseModel*>(&model);
  KP_REQUIRE(k, what, " is KeyPose's (the stereo network); this model is the RGB-D baseline (network: densefusion)");
  return *k;
}

}  // namespace kp
