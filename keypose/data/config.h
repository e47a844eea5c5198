// Training configuration in the reference's YAML format (configs/default_base.yaml and files that
// name it with default_file), loaded into typed structs. Keys the reference uses but this
// project does not implement must keep their neutral values; unknown keys are reported.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "keypose/data/depth_io.h"
#include "keypose/data/model_camera.h"

namespace kp {

struct AugmentConfig {
  double rot_x_deg = 5;       // rot: [x, y, z]; uniform in +-x about the camera x axis; 0: off
  double occ_fraction = 0.2;  // occ_fraction: occluder semi-axes up to 2 sqrt(crop area / pi) times this; 0: off
  double gamma_min = 0.8, gamma_max = 1.2;  // gamma: [min, max]; [] or [1, 1]: off
  double noise = 4.0;                       // noise: sd ~ U(0, noise) / 2 in 0..255 units, twice; 0: off
  double blur_min = 1.0, blur_max = 4.0;    // blur: [min, max] Gaussian sigma in px; []: off
  // Colour jitter (this project's keys; the reference trainer hard-codes them).
  double hue = 0.1;  // hue: max shift as a fraction of the colour circle
  double saturation_min = 0.6, saturation_max = 1.2;
  double contrast_min = 0.7, contrast_max = 1.2;
  double brightness = 32.0;  // in 0..255 units
  bool mirror = false;       // mirror: swap left/right and mirror both about the vertical axis
  double dither = 20;        // dither: crop centre jitter in px (training only)
  // negative_crops (this project's key): the share of training crops placed away from the object
  // (no keypoint inside), where only the finder's loss (loss_find) applies: the whole-image search
  // (keypose/find.h) needs a map that stays low on what no object crop shows. 0: off.
  double negative_crops = 0;
};

struct ModelConfig {
  int num_filters = 48;
  int filter_size = 3;
  int max_dilation = 32;
  int dilation_rep = 1;
  std::vector<int> dilations;  // dilations: explicit list (this project's key); empty: from max_dilation
  double bn_momentum = 0.999, bn_eps = 1e-8;
  bool bn_scale = false;
  bool use_regress = true;  // regression head (else integral)
  bool use_stereo = true;
  bool late_fusion = false;  // late_fusion (this project's key): siamese trunk, disparity from u difference
  double loss_kp = 1.0, loss_proj = 2.5, loss_prob = 0.001, loss_reg = 0.01, loss_onscreen = 0;
  double loss_disparity = 1.0;  // weight of the keypoint loss's disparity term (not in the reference: 1)
  // loss_find (this project's key): > 0 gives the model the finder's head (one map beside the
  // keypoints', peaking at the object's centre; keypose/find.h), trained with this weight
  // (keypose/loss.h). What keypose predict searches without a box. 0: no finder's head.
  double loss_find = 0;
  // find_target (this project's key): what the finder's map is trained towards in a crop with the
  // object. centroid: a Gaussian peak at the keypoints' centroid; mask: the object's own pixels
  // (the frame's NNNNNN_mask.png), so that the map must mark the glass itself, not the place where
  // objects stand (BENCHMARKS.md "Finding the object"). Crops without the object: zero either way.
  enum class FindTarget { centroid, mask };
  FindTarget find_target = FindTarget::centroid;
  bool trains_find_mask() const { return loss_find > 0 && find_target == FindTarget::mask; }
  std::vector<double> loss_kp_step{0, 200}, loss_proj_step{5000, 10000};
  std::vector<int> sym{0};  // symmetric keypoints: their cyclic permutations give equal losses
  int crop_width = 180, crop_height = 120, crop_offset = 30;
  // network (this project's key): keypose, the paper's stereo network (keypose/model.h), or
  // densefusion, the paper's RGB-D baseline (keypose/densefusion.h: colour features of the left
  // crop and a PointNet on the points of the crop's registered depth, fused per point), which
  // reads each frame's NNNNNN_Do.exr or NNNNNN_Dt.exr (`depth`). The heads, fusion and finder
  // keys are KeyPose's; the losses, schedule and augmentation are the same for both.
  enum class Network { keypose, densefusion };
  Network network = Network::keypose;
  tod::DepthSource depth = tod::DepthSource::sensor;  // depth: opaque or sensor (densefusion)
  int num_points = 500;        // num_points: depth points sampled in each crop (densefusion; DenseFusion's 500)
  int global_features = 1024;  // global_features: the pooled feature's width (densefusion; DenseFusion's
                               // 1024); every per-point layer's width scales with it
  bool reads_depth() const { return network == Network::densefusion; }
  static const char* network_name(Network n) { return n == Network::densefusion ? "densefusion" : "keypose"; }
  // head_init (this project's key): scale of the output convolutions' initial (Glorot) weights.
  // 1 is the reference; small values start every prediction at the mean target the output bias
  // is set to, instead of tens of pixels away, which steadies the first steps of small models.
  double head_init = 1;
};

struct TrainConfig {
  int batch_size = 32;
  int steps = 80000;
  // learning_rate: [start, end, lr0, lr1, ...]: lr0 until `start`, then piecewise linear over
  // lr1... spaced evenly up to `end`.
  std::vector<double> learning_rate{20000, 70000, 0.001, 0.0005, 0.0005, 0.0001, 0.00001, 0.000005};
  std::string dset_dir;
  tod::ModelCamera model_camera;  // model_camera: [width, height, fx] (this project's key)
  ModelConfig model;
  AugmentConfig augment;
};

struct LoadedConfig {
  TrainConfig config;
  std::vector<std::string> warnings;         // unknown keys read leniently, with their file and line
  std::vector<std::filesystem::path> files;  // the file and the defaults it pulled in
};

// Reads a config file, following default_file (resolved beside the file, with or without
// ".yaml", then as given). Throws kp::Error naming the file and key for a bad value, and for an
// unknown key (with the closest known one) unless `lenient`, which makes those warnings.
LoadedConfig load_config(const std::filesystem::path& file, bool lenient = false);
// The same from YAML text (base_dir resolves default_file).
LoadedConfig parse_config(const std::string& yaml, const std::string& name, const std::filesystem::path& base_dir,
                          bool lenient = false);

// The config as YAML with every key (reference keys and this project's), so that
// parse_config(to_yaml(c)) gives c back: what a checkpoint stores.
std::string to_yaml(const TrainConfig& c);

// The config trained for `steps` steps instead of its own: every step count of its schedule (the
// learning rate's start and end, the keypoint and projection loss ramps) scaled by steps /
// c.steps, so that `--steps 400` of an 80000-step recipe runs the whole schedule, compressed.
TrainConfig with_steps(const TrainConfig& c, std::int64_t steps);

// The trunk's dilations: the explicit `dilations` list if given, else 1, then dilation_rep + 1
// blocks of 1, 2, 4, ..., max_dilation, then 1: for the defaults the reference code's
// 1,1,2,4,8,16,32,1,2,4,8,16,32,1 (14 layers). The paper's table (two blocks of 1,1,2,...,32, 15
// layers) is `dilations: [1,1,2,4,8,16,32,1,1,2,4,8,16,32,1]`.
std::vector<int> trunk_dilations(const ModelConfig& m);

}  // namespace kp
