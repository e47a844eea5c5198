#include "keypose/data/config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/json_yaml.h"
#include "core/unknown_keys.h"

namespace kp {

namespace {

namespace fs = std::filesystem;

// Reads typed values from one YAML mapping, naming file and key in every error.
class Reader {
 public:
  Reader(const YAML::Node& node, std::string file, std::string prefix)
      : node_(node), file_(std::move(file)), prefix_(std::move(prefix)) {}

  bool has(const char* key) const { return node_[key].IsDefined() && !node_[key].IsNull(); }

  template <class T>
  void get(const char* key, T& out) const {
    if (!has(key)) return;
    try {
      out = node_[key].as<T>();
    } catch (const YAML::Exception&) {
      throw Error(
          detail::concat(file_, ": ", prefix_, key, ": expected ", type_name<T>(), ", got '", dump(node_[key]), "'"));
    }
  }

  Error bad(const char* key, const std::string& why) const {
    return Error(detail::concat(file_, ": ", prefix_, key, " = ", dump(node_[key]), ": ", why));
  }

  // Unknown keys are errors with the closest known key named (warnings when lenient).
  void check_known(const std::vector<std::string>& known, bool lenient, std::vector<std::string>& warnings) const {
    check_keys(node_, known, file_, prefix_, lenient, &warnings);
  }

 private:
  template <class T>
  static const char* type_name() {
    if constexpr (std::is_same_v<T, bool>)
      return "true or false";
    else if constexpr (std::is_integral_v<T>)
      return "an integer";
    else if constexpr (std::is_floating_point_v<T>)
      return "a number";
    else if constexpr (std::is_same_v<T, std::string>)
      return "a string";
    else
      return "a list of numbers";
  }
  static std::string dump(const YAML::Node& n) {
    YAML::Emitter e;
    e << YAML::Flow << n;
    return e.c_str();
  }

  YAML::Node node_;
  std::string file_, prefix_;
};

// key: [min, max] into lo, hi; [] switches the augmentation off (lo = hi = off).
void read_range(const Reader& r, const char* key, double& lo, double& hi, double off) {
  if (!r.has(key)) return;
  std::vector<double> v;
  r.get(key, v);
  if (v.empty()) {
    lo = hi = off;  // an empty list switches the augmentation off
    return;
  }
  if (v.size() != 2 || v[0] > v[1]) throw r.bad(key, "expected [min, max] with min <= max, or [] to switch it off");
  lo = v[0];
  hi = v[1];
}

void apply_model_params(const YAML::Node& node, const std::string& file, TrainConfig& c, bool lenient,
                        std::vector<std::string>& warnings) {
  Reader r(node, file, "model_params.");
  auto& m = c.model;
  auto& a = c.augment;
  if (r.has("batchnorm")) {
    YAML::Node bn = node["batchnorm"];
    if (!bn.IsSequence() || bn.size() != 3) throw r.bad("batchnorm", "expected [decay, epsilon, scale]");
    try {
      m.bn_momentum = bn[0].as<double>();
      m.bn_eps = bn[1].as<double>();
      m.bn_scale = bn[2].as<bool>();
    } catch (const YAML::Exception&) {
      throw r.bad("batchnorm", "expected [decay (number), epsilon (number), scale (true/false)]");
    }
    if (m.bn_momentum < 0 || m.bn_momentum >= 1 || m.bn_eps < 0)
      throw r.bad("batchnorm", "need 0 <= decay < 1, epsilon >= 0");
  }
  r.get("filter_size", m.filter_size);
  if (m.filter_size != 3) throw r.bad("filter_size", "only 3x3 trunk filters are implemented");
  r.get("num_filters", m.num_filters);
  if (m.num_filters < 1) throw r.bad("num_filters", "must be positive");
  r.get("max_dilation", m.max_dilation);
  if (m.max_dilation < 1 || (m.max_dilation & (m.max_dilation - 1)))
    throw r.bad("max_dilation", "must be a power of two");
  r.get("dilation_rep", m.dilation_rep);
  if (m.dilation_rep < 0) throw r.bad("dilation_rep", "must be >= 0");
  r.get("dilations", m.dilations);
  for (int d : m.dilations)
    if (d < 1) throw r.bad("dilations", "every dilation must be >= 1");
  r.get("use_regress", m.use_regress);
  r.get("use_stereo", m.use_stereo);
  r.get("late_fusion", m.late_fusion);
  if (m.late_fusion && !m.use_stereo) throw r.bad("late_fusion", "late fusion needs use_stereo: True");
  r.get("loss_kp", m.loss_kp);
  r.get("loss_proj", m.loss_proj);
  r.get("loss_prob", m.loss_prob);
  r.get("loss_reg", m.loss_reg);
  r.get("loss_disparity", m.loss_disparity);
  if (!(m.loss_disparity > 0)) throw r.bad("loss_disparity", "must be positive");
  r.get("loss_find", m.loss_find);
  if (!(m.loss_find >= 0)) throw r.bad("loss_find", "must be >= 0");
  if (m.loss_find > 0 && m.use_regress)
    throw r.bad("loss_find", "the finder's head is for the integral head; set use_regress: False");
  if (r.has("find_target")) {
    std::string target;
    r.get("find_target", target);
    if (target == "centroid")
      m.find_target = ModelConfig::FindTarget::centroid;
    else if (target == "mask")
      m.find_target = ModelConfig::FindTarget::mask;
    else
      throw r.bad("find_target", "expected centroid or mask");
    if (m.loss_find == 0) throw r.bad("find_target", "trains the finder's head; set loss_find");
  }
  if (r.has("network")) {
    std::string network;
    r.get("network", network);
    using N = ModelConfig::Network;
    if (network != ModelConfig::network_name(N::keypose) && network != ModelConfig::network_name(N::densefusion))
      throw r.bad("network", "expected keypose or densefusion");
    m.network = network == ModelConfig::network_name(N::densefusion) ? N::densefusion : N::keypose;
  }
  if (r.has("depth")) {
    std::string depth;
    r.get("depth", depth);
    const auto source = tod::parse_depth_source(depth);
    if (!source) throw r.bad("depth", "expected opaque (NNNNNN_Do.exr) or sensor (NNNNNN_Dt.exr)");
    m.depth = *source;
  }
  r.get("num_points", m.num_points);
  if (m.num_points < 1 || m.num_points > 20000) throw r.bad("num_points", "must be 1 to 20000");
  r.get("global_features", m.global_features);
  if (m.global_features < 32 || m.global_features > 65536 || m.global_features % 32 != 0)
    throw r.bad("global_features", "must be a multiple of 32 from 32 to 65536 (every layer's width scales with it)");
  for (const char* k : {"depth", "num_points", "global_features"})
    if (r.has(k) && !m.reads_depth()) throw r.bad(k, "is for the RGB-D baseline; set network: densefusion");
  r.get("loss_onscreen", m.loss_onscreen);
  if (m.loss_onscreen != 0) throw r.bad("loss_onscreen", "the on-screen loss is not implemented; set it to 0");
  r.get("loss_kp_step", m.loss_kp_step);
  r.get("loss_proj_step", m.loss_proj_step);
  for (const char* k : {"loss_kp_step", "loss_proj_step"}) {
    const auto& v = std::string(k) == "loss_kp_step" ? m.loss_kp_step : m.loss_proj_step;
    if (v.size() != 2 || v[0] > v[1]) throw r.bad(k, "expected [start step, full-weight step]");
  }
  r.get("sym", m.sym);
  r.get("head_init", m.head_init);
  if (m.head_init < 0 || m.head_init > 1) throw r.bad("head_init", "must be in [0, 1]");
  if (r.has("crop")) {
    std::vector<int> crop;
    r.get("crop", crop);
    if (crop.size() != 3 || crop[0] < 8 || crop[1] < 8 || crop[2] < 0)
      throw r.bad("crop", "expected [width, height, right offset]");
    m.crop_width = crop[0];
    m.crop_height = crop[1];
    m.crop_offset = crop[2];
  }

  r.get("noise", a.noise);
  if (a.noise < 0) throw r.bad("noise", "must be >= 0");
  read_range(r, "gamma", a.gamma_min, a.gamma_max, 1.0);
  read_range(r, "blur", a.blur_min, a.blur_max, 0.0);
  std::vector<double> v;
  r.get("occ_fraction", a.occ_fraction);
  if (a.occ_fraction < 0 || a.occ_fraction > 1) throw r.bad("occ_fraction", "must be in [0, 1]");
  if (r.has("rot")) {
    v.clear();
    r.get("rot", v);
    if (v.empty()) v = {0, 0, 0};
    if (v.size() != 3) throw r.bad("rot", "expected [x, y, z] in degrees");
    if (v[1] != 0 || v[2] != 0)
      throw r.bad("rot", "only rotation about the camera x axis keeps a stereo pair rectified; y and z must be 0");
    a.rot_x_deg = v[0];
  }
  for (const char* k : {"motion", "shear", "scale"}) {
    if (!r.has(k)) continue;
    v.clear();
    r.get(k, v);
    for (double x : v)
      if (x != 0) throw r.bad(k, "this augmentation is not implemented; leave it empty or zero");
  }
  r.get("mirror", a.mirror);
  r.get("dither", a.dither);
  r.get("negative_crops", a.negative_crops);
  if (!(a.negative_crops >= 0 && a.negative_crops <= 0.9)) throw r.bad("negative_crops", "must be in [0, 0.9]");
  if (a.negative_crops > 0 && m.loss_find == 0)
    throw r.bad("negative_crops", "crops away from the object train only the finder's head; set loss_find");
  if (m.reads_depth() && m.loss_find > 0)
    throw r.bad("loss_find", "the finder's head is KeyPose's; network: densefusion has none");
  r.get("hue", a.hue);
  read_range(r, "saturation", a.saturation_min, a.saturation_max, 1.0);
  read_range(r, "contrast", a.contrast_min, a.contrast_max, 1.0);
  r.get("brightness", a.brightness);

  r.check_known({"batchnorm",
                 "filter_size",
                 "loss_prob",
                 "loss_onscreen",
                 "loss_kp",
                 "loss_kp_step",
                 "loss_proj",
                 "loss_proj_step",
                 "loss_reg",
                 "loss_disparity",
                 "num_filters",
                 "noise",
                 "gamma",
                 "motion",
                 "blur",
                 "occ_fraction",
                 "rot",
                 "shear",
                 "scale",
                 "max_dilation",
                 "sym",
                 "use_regress",
                 "use_stereo",
                 "dilation_rep",
                 "crop",
                 "dilations",
                 "mirror",
                 "dither",
                 "hue",
                 "saturation",
                 "contrast",
                 "brightness",
                 "late_fusion",
                 "head_init",
                 "loss_find",
                 "negative_crops",
                 "find_target",
                 "network",
                 "depth",
                 "num_points",
                 "global_features"},
                lenient, warnings);
}

void apply(const YAML::Node& root, const std::string& file, TrainConfig& c, bool lenient,
           std::vector<std::string>& warnings) {
  Reader r(root, file, "");
  r.get("batch_size", c.batch_size);
  if (c.batch_size < 1) throw r.bad("batch_size", "must be positive");
  r.get("steps", c.steps);
  if (c.steps < 0) throw r.bad("steps", "must be >= 0");
  r.get("learning_rate", c.learning_rate);
  if (c.learning_rate.size() < 3 || c.learning_rate[0] > c.learning_rate[1])
    throw r.bad("learning_rate", "expected [start step, end step, lr0, lr1, ...]");
  r.get("dset_dir", c.dset_dir);
  if (r.has("model_camera")) {
    std::vector<double> mc;
    r.get("model_camera", mc);
    if (mc.size() != 3 || mc[0] < 16 || mc[1] < 16 || mc[2] <= 0)
      throw r.bad("model_camera", "expected [width, height, fx]");
    c.model_camera = {static_cast<int>(mc[0]), static_cast<int>(mc[1]), mc[2]};
  }
  if (r.has("model_params")) {
    if (!root["model_params"].IsMap()) throw r.bad("model_params", "expected a mapping");
    apply_model_params(root["model_params"], file, c, lenient, warnings);
  }
  r.check_known({"batch_size", "learning_rate", "steps", "model_params", "default_file", "dset_dir", "model_camera"},
                lenient, warnings);
}

fs::path resolve_default(const std::string& name, const fs::path& base_dir, const std::string& file) {
  const fs::path given(name);
  std::error_code ec;  // a name the file system refuses (too long, ...) is one that is not found
  for (const fs::path& p : {base_dir / given.filename(), base_dir / (given.filename().string() + ".yaml"),
                            base_dir / given, base_dir / (name + ".yaml"), given, fs::path(name + ".yaml")})
    if (fs::is_regular_file(p, ec)) return p;
  throw Error(detail::concat(file, ": default_file '", name, "' not found beside it (",
                             (base_dir / given.filename()).string(), "[.yaml]) or as given"));
}

LoadedConfig parse_impl(const std::string& text, const std::string& name, const fs::path& base_dir, int depth,
                        bool lenient) {
  KP_REQUIRE(depth < 8, name, ": default_file chain deeper than 8 (a cycle?)");
  YAML::Node root = parse_yaml(text, name);
  LoadedConfig out;
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  KP_REQUIRE(root.IsMap(), name, ": expected a YAML mapping of keys at the top level");
  // A value of another kind than its key takes (a list where a name goes) that the key's own
  // check does not catch still names the file and the line.
  try {
    if (root["default_file"].IsDefined()) {
      const YAML::Node d = root["default_file"];
      KP_REQUIRE(d.IsScalar(), name, ":", d.Mark().line + 1, ": default_file must be a file name");
      const fs::path base = resolve_default(d.as<std::string>(), base_dir, name);
      out = parse_impl(read_text_file(base, "the config file"), base.string(), base.parent_path(), depth + 1, lenient);
    }
    apply(root, name, out.config, lenient, out.warnings);
  } catch (const YAML::Exception& e) {
    throw Error(detail::concat(name, ":", e.mark.line + 1, ":", e.mark.column + 1, ": ", e.msg));
  }
  out.files.insert(out.files.begin(), name);
  return out;
}

}  // namespace

LoadedConfig parse_config(const std::string& yaml, const std::string& name, const fs::path& base_dir, bool lenient) {
  return parse_impl(yaml, name, base_dir, 0, lenient);
}

LoadedConfig load_config(const fs::path& file, bool lenient) {
  return parse_impl(read_text_file(file, "the config file"), file.string(), file.parent_path(), 0, lenient);
}

TrainConfig with_steps(const TrainConfig& c, std::int64_t steps) {
  TrainConfig r = c;
  if (c.steps <= 0 || steps == c.steps) return r;
  const double f = static_cast<double>(steps) / static_cast<double>(c.steps);
  r.steps = static_cast<int>(steps);
  for (int i = 0; i < 2; ++i) r.learning_rate[static_cast<std::size_t>(i)] = std::round(c.learning_rate[i] * f);
  for (auto* ramp : {&r.model.loss_kp_step, &r.model.loss_proj_step})
    for (double& x : *ramp) x = std::round(x * f);
  return r;
}

std::string to_yaml(const TrainConfig& c) {
  const ModelConfig& m = c.model;
  const AugmentConfig& a = c.augment;
  YAML::Emitter e;
  e.SetDoublePrecision(17);
  auto flow = [&](const auto& v) {
    e << YAML::Flow << YAML::BeginSeq;
    for (const auto& x : v) e << x;
    e << YAML::EndSeq;
  };
  auto range = [&](double lo, double hi, double off) {
    if (lo == off && hi == off)
      flow(std::vector<double>{});
    else
      flow(std::vector<double>{lo, hi});
  };
  e << YAML::BeginMap;
  e << YAML::Key << "batch_size" << YAML::Value << c.batch_size;
  e << YAML::Key << "learning_rate" << YAML::Value;
  flow(c.learning_rate);
  e << YAML::Key << "steps" << YAML::Value << c.steps;
  if (!c.dset_dir.empty()) e << YAML::Key << "dset_dir" << YAML::Value << c.dset_dir;
  e << YAML::Key << "model_camera" << YAML::Value;
  flow(std::vector<double>{static_cast<double>(c.model_camera.width), static_cast<double>(c.model_camera.height),
                           c.model_camera.fx});
  e << YAML::Key << "model_params" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "batchnorm" << YAML::Value << YAML::Flow << YAML::BeginSeq << m.bn_momentum << m.bn_eps
    << m.bn_scale << YAML::EndSeq;
  e << YAML::Key << "filter_size" << YAML::Value << m.filter_size;
  e << YAML::Key << "num_filters" << YAML::Value << m.num_filters;
  e << YAML::Key << "max_dilation" << YAML::Value << m.max_dilation;
  e << YAML::Key << "dilation_rep" << YAML::Value << m.dilation_rep;
  if (!m.dilations.empty()) {
    e << YAML::Key << "dilations" << YAML::Value;
    flow(m.dilations);
  }
  e << YAML::Key << "use_regress" << YAML::Value << m.use_regress;
  e << YAML::Key << "use_stereo" << YAML::Value << m.use_stereo;
  e << YAML::Key << "late_fusion" << YAML::Value << m.late_fusion;
  e << YAML::Key << "loss_kp" << YAML::Value << m.loss_kp;
  e << YAML::Key << "loss_kp_step" << YAML::Value;
  flow(m.loss_kp_step);
  e << YAML::Key << "loss_proj" << YAML::Value << m.loss_proj;
  e << YAML::Key << "loss_proj_step" << YAML::Value;
  flow(m.loss_proj_step);
  e << YAML::Key << "loss_prob" << YAML::Value << m.loss_prob;
  e << YAML::Key << "loss_reg" << YAML::Value << m.loss_reg;
  e << YAML::Key << "loss_onscreen" << YAML::Value << m.loss_onscreen;
  e << YAML::Key << "loss_disparity" << YAML::Value << m.loss_disparity;
  if (m.loss_find > 0) e << YAML::Key << "loss_find" << YAML::Value << m.loss_find;
  // Only beside loss_find, which it needs (a config whose later file switched the finder off).
  if (m.trains_find_mask()) e << YAML::Key << "find_target" << YAML::Value << "mask";
  if (m.reads_depth()) {
    e << YAML::Key << "network" << YAML::Value << ModelConfig::network_name(m.network);
    e << YAML::Key << "depth" << YAML::Value << tod::depth_source_name(m.depth);
    e << YAML::Key << "num_points" << YAML::Value << m.num_points;
    e << YAML::Key << "global_features" << YAML::Value << m.global_features;
  }
  e << YAML::Key << "sym" << YAML::Value;
  flow(m.sym);
  e << YAML::Key << "head_init" << YAML::Value << m.head_init;
  e << YAML::Key << "crop" << YAML::Value;
  flow(std::vector<int>{m.crop_width, m.crop_height, m.crop_offset});
  e << YAML::Key << "rot" << YAML::Value;
  flow(std::vector<double>{a.rot_x_deg, 0, 0});
  e << YAML::Key << "occ_fraction" << YAML::Value << a.occ_fraction;
  e << YAML::Key << "gamma" << YAML::Value;
  range(a.gamma_min, a.gamma_max, 1.0);
  e << YAML::Key << "noise" << YAML::Value << a.noise;
  e << YAML::Key << "blur" << YAML::Value;
  range(a.blur_min, a.blur_max, 0.0);
  e << YAML::Key << "hue" << YAML::Value << a.hue;
  e << YAML::Key << "saturation" << YAML::Value;
  range(a.saturation_min, a.saturation_max, 1.0);
  e << YAML::Key << "contrast" << YAML::Value;
  range(a.contrast_min, a.contrast_max, 1.0);
  e << YAML::Key << "brightness" << YAML::Value << a.brightness;
  e << YAML::Key << "mirror" << YAML::Value << a.mirror;
  e << YAML::Key << "dither" << YAML::Value << a.dither;
  if (a.negative_crops > 0) e << YAML::Key << "negative_crops" << YAML::Value << a.negative_crops;
  e << YAML::EndMap << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

std::vector<int> trunk_dilations(const ModelConfig& m) {
  if (!m.dilations.empty()) return m.dilations;
  std::vector<int> d{1};
  for (int r = 0; r <= m.dilation_rep; ++r)
    for (int x = 1; x <= m.max_dilation; x *= 2) d.push_back(x);
  d.push_back(1);
  return d;
}

}  // namespace kp
