// Whether a crop is like those the model was trained on: the check behind predict's "unlike the
// training data" warning. Two measurements of each crop, each set against what the model's own
// training crops gave (familiarity.json in the model folder, written by keypose train):
//  - features: every trunk layer's output averaged over the crop, and its Mahalanobis distance
//    from the training crops' mean (their covariance shrunk 10 % toward its diagonal); the
//    largest over the layers. Catches inputs with nothing of the training scenes (a blank pair).
//  - mirror: the disparity the network gives on the mirror image (the pair swapped and flipped,
//    the crop at the mirror of the object) against the plain one, the largest difference over
//    the keypoints in model-camera px. A network that has the scene's geometry right gives the
//    same both ways; on the dataset's real frames the demo's model is 8 px apart where 99.5 % of
//    its training crops are within 6 (BENCHMARKS.md, "Frames unlike the training data").
// Each comes as a ratio to its threshold: 1.25 x (features) and 1.1 x (mirror) the 99.5th
// percentile of the training crops. Above 1: unfamiliar.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace kp {

// What the check measures of one crop.
struct FamiliarityMeasure {
  std::vector<std::vector<float>> layer_means;  // per trunk layer, C values
  std::optional<double> mirror_px;              // none when the mirror image's crop leaves the image
};

struct FamiliarityScore {
  double features = 0;           // ratio to the threshold
  std::optional<double> mirror;  // ratio to the threshold, when measured
  bool unfamiliar() const { return features > 1 || (mirror && *mirror > 1); }
};

struct FamiliarityFile;

class FamiliarityModel {
 public:
  static constexpr double kQuantile = 0.995, kFeatureMargin = 1.25, kMirrorMargin = 1.1, kShrink = 0.1;
  static constexpr int kMinCrops = 40;
  static constexpr const char* kFile = "familiarity.json";

  // From the measurements of training crops: the even-indexed ones fit each layer's mean and
  // covariance, the odd-indexed ones set the thresholds (crops score closer to a mean they
  // helped fit). `step`: the checkpoint's, so a check left from other weights is known. Throws with fewer than
  // kMinCrops crops or measurements of unequal shapes.
  static FamiliarityModel fit(std::span<const FamiliarityMeasure> crops, const std::string& source, std::int64_t step);
  FamiliarityScore score(const FamiliarityMeasure& m) const;

  nlohmann::json to_json() const;
  // `what` names the file in errors.
  static FamiliarityModel from_json(const nlohmann::json& j, const std::string& what);
  // The model folder's familiarity.json; none when it has none (a model from before the check).
  static std::optional<FamiliarityModel> read(const std::filesystem::path& model_dir);
  // The check for the checkpoint of `step` with `layers` trunk layers in `model_dir` (predict,
  // eval): a file of another step is not used, and the note says so; one of another model
  // (another layer count) or a corrupt one throws.
  static FamiliarityFile load(const std::filesystem::path& model_dir, std::int64_t step, std::size_t layers);
  void write(const std::filesystem::path& model_dir) const;

  int samples() const { return samples_; }
  std::int64_t step() const { return step_; }
  std::size_t layers() const { return layers_.size(); }

 private:
  struct Layer {
    Eigen::VectorXd mean;
    Eigen::MatrixXd inverse_covariance;
    double threshold = 0;
    double distance(const std::vector<float>& x) const;
  };
  std::vector<Layer> layers_;
  double mirror_threshold_px_ = 0;
  int samples_ = 0;
  std::int64_t step_ = 0;
  std::string source_;
};

// What a model folder's familiarity.json gives the checkpoint it sits beside.
struct FamiliarityFile {
  std::optional<FamiliarityModel> check;  // none: no file, or one of another step
  std::string note;                       // why there is none (for a message); empty when there is a check
  bool stale = false;                     // a file of other weights: worth saying even where a missing one is not
};

}  // namespace kp
