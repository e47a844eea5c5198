#include "keypose/familiarity.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_yaml.h"
#include "core/order_statistics.h"

namespace kp {

namespace {

Eigen::VectorXd as_vector(const std::vector<float>& x) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(x.size()));
  for (std::size_t i = 0; i < x.size(); ++i) v[static_cast<Eigen::Index>(i)] = x[i];
  return v;
}

std::vector<double> flat(const Eigen::MatrixXd& m) { return {m.data(), m.data() + m.size()}; }

}  // namespace

double FamiliarityModel::Layer::distance(const std::vector<float>& x) const {
  const Eigen::VectorXd d = as_vector(x) - mean;
  return std::sqrt(std::max(0.0, d.dot(inverse_covariance * d)));
}

FamiliarityModel FamiliarityModel::fit(std::span<const FamiliarityMeasure> crops, const std::string& source,
                                       std::int64_t step) {
  KP_REQUIRE(crops.size() >= static_cast<std::size_t>(kMinCrops), "familiarity: ", crops.size(),
             " training crops measured; the check needs at least ", kMinCrops);
  const std::size_t layers = crops.front().layer_means.size();
  KP_REQUIRE(layers > 0, "familiarity: the measurements hold no trunk layers");
  for (const auto& c : crops) {
    KP_REQUIRE(c.layer_means.size() == layers, "familiarity: measurements of ", c.layer_means.size(), " and ", layers,
               " layers");
    for (std::size_t l = 0; l < layers; ++l)
      KP_REQUIRE(c.layer_means[l].size() == crops.front().layer_means[l].size(),
                 "familiarity: measurements of unequal width in layer ", l);
  }
  FamiliarityModel m;
  m.samples_ = static_cast<int>(crops.size());
  m.source_ = source;
  m.step_ = step;
  for (std::size_t l = 0; l < layers; ++l) {
    const Eigen::Index c = static_cast<Eigen::Index>(crops.front().layer_means[l].size());
    Layer layer;
    layer.mean = Eigen::VectorXd::Zero(c);
    std::size_t n = 0;
    for (std::size_t i = 0; i < crops.size(); i += 2, ++n) layer.mean += as_vector(crops[i].layer_means[l]);
    layer.mean /= static_cast<double>(n);
    Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(c, c);
    for (std::size_t i = 0; i < crops.size(); i += 2) {
      const Eigen::VectorXd d = as_vector(crops[i].layer_means[l]) - layer.mean;
      cov += d * d.transpose();
    }
    cov /= static_cast<double>(n - 1);
    // Shrunk toward the diagonal (fewer crops than a full covariance wants), and a floor so a
    // channel that never varies (a dead ReLU) does not divide by zero.
    const Eigen::MatrixXd diag = cov.diagonal().asDiagonal();
    cov = (1 - kShrink) * cov + kShrink * diag;
    const double floor = 1e-6 * std::max(cov.trace() / static_cast<double>(c), 1e-12);
    cov += floor * Eigen::MatrixXd::Identity(c, c);
    layer.inverse_covariance = cov.ldlt().solve(Eigen::MatrixXd::Identity(c, c));
    std::vector<double> held;
    for (std::size_t i = 1; i < crops.size(); i += 2) held.push_back(layer.distance(crops[i].layer_means[l]));
    layer.threshold = kFeatureMargin * quantile(held, kQuantile);
    KP_REQUIRE(std::isfinite(layer.threshold) && layer.threshold > 0, "familiarity: layer ", l,
               " gives no usable threshold (", layer.threshold, ")");
    m.layers_.push_back(std::move(layer));
  }
  std::vector<double> mirror;
  for (const auto& c : crops)
    if (c.mirror_px) mirror.push_back(*c.mirror_px);
  KP_REQUIRE(mirror.size() >= static_cast<std::size_t>(kMinCrops), "familiarity: ", mirror.size(),
             " training crops have a mirror image inside the image; the check needs at least ", kMinCrops);
  // A floor of 0.5 model px: a model that agrees with itself to the pixel everywhere is not
  // made to flag sub-pixel differences.
  m.mirror_threshold_px_ = std::max(0.5, kMirrorMargin * quantile(mirror, kQuantile));
  return m;
}

FamiliarityScore FamiliarityModel::score(const FamiliarityMeasure& x) const {
  KP_REQUIRE(x.layer_means.size() == layers_.size(), "familiarity: a measurement of ", x.layer_means.size(),
             " trunk layers for a check of ", layers_.size());
  FamiliarityScore s;
  for (std::size_t l = 0; l < layers_.size(); ++l) {
    KP_REQUIRE(static_cast<Eigen::Index>(x.layer_means[l].size()) == layers_[l].mean.size(), "familiarity: layer ", l,
               " has ", x.layer_means[l].size(), " channels, the check ", layers_[l].mean.size());
    s.features = std::max(s.features, layers_[l].distance(x.layer_means[l]) / layers_[l].threshold);
  }
  if (x.mirror_px) s.mirror = *x.mirror_px / mirror_threshold_px_;
  return s;
}

nlohmann::json FamiliarityModel::to_json() const {
  nlohmann::json layers = nlohmann::json::array();
  for (const auto& l : layers_)
    layers.push_back(
        {{"mean", flat(l.mean)}, {"inverse_covariance", flat(l.inverse_covariance)}, {"threshold", l.threshold}});
  return {{"format", "keypose-familiarity"},
          {"version", 1},
          {"source", source_},
          {"step", step_},
          {"samples", samples_},
          {"rule",
           "features: the largest over the trunk layers of the Mahalanobis distance of the layer's crop-averaged "
           "output, over 1.25 x its 99.5th percentile on the training crops; mirror: the largest disparity "
           "difference of the keypoints between the plain and the mirrored prediction (model px), over 1.1 x its "
           "99.5th percentile. Above 1 is unfamiliar"},
          {"mirror_threshold_px", mirror_threshold_px_},
          {"layers", layers}};
}

FamiliarityModel FamiliarityModel::from_json(const nlohmann::json& j, const std::string& what) {
  try {
    KP_REQUIRE(j.value("format", "") == "keypose-familiarity", "not a familiarity file (format \"",
               j.value("format", ""), "\")");
    FamiliarityModel m;
    m.source_ = j.at("source").get<std::string>();
    m.samples_ = static_cast<int>(json_int(j, "samples", what, kMinCrops, 1 << 30));
    m.step_ = json_int(j, "step", what, 0, INT64_MAX);
    m.mirror_threshold_px_ = j.at("mirror_threshold_px").get<double>();
    KP_REQUIRE(m.mirror_threshold_px_ > 0, "mirror_threshold_px must be positive");
    for (const auto& l : j.at("layers")) {
      const auto mean = l.at("mean").get<std::vector<double>>();
      const auto inv = l.at("inverse_covariance").get<std::vector<double>>();
      KP_REQUIRE(!mean.empty() && inv.size() == mean.size() * mean.size(), "a layer of ", mean.size(), " means has ",
                 inv.size(), " covariance entries");
      Layer layer;
      layer.mean = Eigen::Map<const Eigen::VectorXd>(mean.data(), static_cast<Eigen::Index>(mean.size()));
      const Eigen::Index c = layer.mean.size();
      layer.inverse_covariance = Eigen::Map<const Eigen::MatrixXd>(inv.data(), c, c);
      layer.threshold = l.at("threshold").get<double>();
      KP_REQUIRE(layer.threshold > 0, "a layer's threshold must be positive");
      m.layers_.push_back(std::move(layer));
    }
    KP_REQUIRE(!m.layers_.empty(), "no layers");
    return m;
  } catch (const nlohmann::json::exception& e) {
    throw Error(detail::concat(what, ": ", e.what()));
  } catch (const Error& e) { throw Error(detail::concat(what, ": ", e.what())); }
}

std::optional<FamiliarityModel> FamiliarityModel::read(const std::filesystem::path& model_dir) {
  const std::filesystem::path file = model_dir / kFile;
  if (!std::filesystem::exists(file)) return std::nullopt;
  return from_json(read_json_file(file, "the familiarity check"), file.string());
}

FamiliarityFile FamiliarityModel::load(const std::filesystem::path& model_dir, std::int64_t step, std::size_t layers) {
  const std::string file = (model_dir / kFile).string();
  std::optional<FamiliarityModel> f = read(model_dir);
  if (!f)
    return {std::nullopt,
            detail::concat(model_dir.string(), " has no ", kFile, ": no familiarity check (keypose calibrate adds it)"),
            false};
  KP_REQUIRE(f->layers() == layers, file, " has ", f->layers(), " trunk layers, the model ", layers,
             " (calibrated for another model: keypose calibrate writes it again)");
  if (f->step() != step)
    return {std::nullopt,
            detail::concat(file, " was calibrated at step ", f->step(), ", the model is at step ", step,
                           ": no familiarity check (keypose calibrate renews it)"),
            true};
  return {std::move(f), "", false};
}

void FamiliarityModel::write(const std::filesystem::path& model_dir) const {
  const std::string text = to_json().dump() + "\n";
  write_atomically(model_dir / kFile, [&](std::ostream& os) { os << text; });
}

}  // namespace kp
