#include "keypose/evaluate.h"

#include "keypose/densefusion.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/order_statistics.h"
#include "keypose/data/augment.h"
#include "keypose/data/targets.h"
#include "keypose/loss.h"

namespace kp {

namespace {

Eigen::Vector3d to_xyz(const tod::HostBatch& b, std::size_t s, const Eigen::Vector3d& uvd_px) {
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = b.crop_to_camera[s * 16 + static_cast<std::size_t>(i)];
  const Eigen::Vector4d h = m * uvd_px.homogeneous();
  return h.head<3>() / h.w();
}

}  // namespace

std::string object_of(const std::string& source) { return source.substr(0, source.find('/')); }

MetricSummary summarize(const std::vector<KeypointResult>& r) {
  MetricSummary m;
  if (r.empty()) return m;
  std::vector<double> err;
  std::vector<int> samples;
  for (const auto& k : r) {
    err.push_back(k.error_mm);
    m.mae_mm += k.error_mm;
    m.uv_px += k.uv_px;
    m.disparity_px += k.disparity_px;
    m.under_2cm += k.error_mm < 20.0;
    samples.push_back(k.sample);
  }
  std::sort(samples.begin(), samples.end());
  m.samples = static_cast<int>(std::unique(samples.begin(), samples.end()) - samples.begin());
  m.keypoints = static_cast<int>(r.size());
  const double n = static_cast<double>(r.size());
  m.mae_mm /= n;
  m.uv_px /= n;
  m.disparity_px /= n;
  m.under_2cm /= n;
  // AUC: mean over thresholds 0..10 cm of the fraction of keypoints under the threshold.
  std::sort(err.begin(), err.end());
  constexpr int kSteps = 1000;
  double area = 0;
  for (int i = 0; i < kSteps; ++i) {
    const double t = (i + 0.5) * kAucRangeMm / kSteps;
    area += static_cast<double>(std::lower_bound(err.begin(), err.end(), t) - err.begin()) / n;
  }
  m.auc_10cm = area / kSteps;
  m.p90_mm = quantile(err, 0.9);
  m.p99_mm = quantile(err, 0.99);
  return m;
}

void score_batch(const tod::HostBatch& b, const std::vector<float>& pred, const ModelSpec& spec,
                 const std::vector<std::vector<int>>& perms, std::vector<KeypointResult>& out) {
  const int k = b.num_kp, w = spec.crop_width, h = spec.crop_height;
  KP_REQUIRE(pred.size() == static_cast<std::size_t>(b.size * k * 3), "score: ", pred.size(), " predictions for ",
             b.size, " samples of ", k, " keypoints");
  for (int s = 0; s < b.size; ++s) {
    const auto us = static_cast<std::size_t>(s);
    add_best_order(perms, k, out, [&](int j, int label) {
      const std::size_t pj = us * k + static_cast<std::size_t>(j), lj = us * k + static_cast<std::size_t>(label);
      KeypointResult r;
      r.source = b.sources[us];
      const Eigen::Vector3d p = pixel_uvd({pred[pj * 3], pred[pj * 3 + 1], pred[pj * 3 + 2]}, w, h);
      const Eigen::Vector3d t(b.uvd[lj * 3], b.uvd[lj * 3 + 1], b.uvd[lj * 3 + 2]);
      const Eigen::Vector3d origin(b.crop_origin[us * 3], b.crop_origin[us * 3 + 2], 0);
      r.predicted_uvd = p + origin;
      r.true_uvd = t + origin;
      r.predicted_xyz = to_xyz(b, us, p);
      r.true_xyz = to_xyz(b, us, t);
      return r;
    });
  }
}

void add_best_order(const std::vector<std::vector<int>>& perms, int k, std::vector<KeypointResult>& out,
                    const std::function<KeypointResult(int j, int label)>& result) {
  const int sample = out.empty() ? 0 : out.back().sample + 1;
  std::vector<KeypointResult> best;
  double best_sum = INFINITY;
  for (const auto& perm : perms) {
    std::vector<KeypointResult> rs;
    double sum = 0;
    for (int j = 0; j < k; ++j) {
      KeypointResult r = result(j, perm[static_cast<std::size_t>(j)]);
      r.sample = sample;
      r.keypoint = perm[static_cast<std::size_t>(j)];
      r.error_mm = (r.predicted_xyz - r.true_xyz).norm() * 1000.0;
      r.uv_px = (r.predicted_uvd - r.true_uvd).head<2>().norm();
      r.disparity_px = std::abs(r.predicted_uvd.z() - r.true_uvd.z());
      sum += r.error_mm;
      rs.push_back(r);
    }
    if (sum < best_sum) {
      best_sum = sum;
      best = rs;
    }
  }
  std::sort(best.begin(), best.end(), [](const auto& a, const auto& c) { return a.keypoint < c.keypoint; });
  out.insert(out.end(), best.begin(), best.end());
}

void finish_report(EvalReport& r) {
  r.overall = summarize(r.keypoints);
  std::map<std::string, std::vector<KeypointResult>> by;
  for (const auto& k : r.keypoints) by[object_of(k.source)].push_back(k);
  for (const auto& [o, ks] : by) r.objects[o] = summarize(ks);
  std::vector<std::vector<KeypointResult>> by_keypoint;
  for (const auto& k : r.keypoints) {
    const auto i = static_cast<std::size_t>(k.keypoint);
    if (by_keypoint.size() <= i) by_keypoint.resize(i + 1);
    by_keypoint[i].push_back(k);
  }
  r.per_keypoint.clear();
  for (const auto& ks : by_keypoint) r.per_keypoint.push_back(summarize(ks));
}

namespace {

// Batches of the chosen crops (mirrored: test-time mirroring's pass), handed to `f` in order.
template <class F>
std::vector<std::string> for_each_batch(const tod::Dataset& data, const TrainConfig& config, int batch_size,
                                        const EvalCrops& crops, bool mirrored, std::size_t& total, F f) {
  tod::LoaderOptions o;
  o.batch_size = batch_size;
  o.training = crops.jittered;
  o.seed = crops.seed;
  o.mirror = mirrored;
  tod::Loader loader(data, config, o);
  if (crops.jittered) {
    KP_REQUIRE(crops.samples > 0, "evaluate: jittered crops need a sample count");
    total = static_cast<std::size_t>(crops.samples);
    for (int done = 0; done < crops.samples; done += batch_size) {
      tod::HostBatch b = *loader.next();
      if (crops.samples - done < b.size) {  // keep exactly `samples`
        const int keep = crops.samples - done;
        tod::HostBatch cut = b;
        cut.size = keep;
        cut.sources.resize(static_cast<std::size_t>(keep));
        b = std::move(cut);
      }
      f(b);
    }
    return {};
  }
  total = loader.frames();
  while (auto b = loader.next()) f(*b);
  return loader.stats().dropped_sources;
}

// The network's normalised uvd [n, K, 3] of a batch; adds the pass's device time to ms.
std::vector<float> forward_batch(Context& ctx, KeypointNetwork& model, const tod::HostBatch& b, double& ms) {
  Tape tape;
  tape.set_enabled(false);
  // A batch cut short (jittered crops) keeps its full image buffer: upload the first b.size.
  const std::int64_t n = b.size;
  const std::size_t values = static_cast<std::size_t>(n) * 6 * b.height * b.width;
  const Tensor images = Tensor::from(ctx, {n, 6, b.height, b.width}, std::span<const float>(b.images.data(), values));
  const std::optional<PointInputs> points = upload_points_if_any(ctx, b);
  const auto out = model.forward(tape, network_input(make_var(images), points), false);
  std::vector<float> pred = out.uvd->value.download();
  ms += ctx.stream().last_submit_ms();
  return pred;
}

// Sample s's predicted keypoints as (u, v, d) in the model image (the left crop's origin added).
std::vector<Eigen::Vector3d> image_uvd(const tod::HostBatch& b, std::size_t s, const std::vector<float>& pred,
                                       const ModelSpec& spec) {
  const auto k = static_cast<std::size_t>(b.num_kp);
  const Eigen::Vector3d origin(b.crop_origin[s * 3], b.crop_origin[s * 3 + 2], 0);
  std::vector<Eigen::Vector3d> r;
  for (std::size_t j = 0; j < k; ++j) {
    const std::size_t i = (s * k + j) * 3;
    r.push_back(pixel_uvd({pred[i], pred[i + 1], pred[i + 2]}, spec.crop_width, spec.crop_height) + origin);
  }
  return r;
}

using FramePoints = std::map<std::string, std::vector<Eigen::Vector3d>>;

// Averages each sample's prediction with its frame's mirrored one (already in the unmirrored
// image), taken in the keypoint order closest to it; frames without one are listed in `alone`.
void average_with_mirrored(const tod::HostBatch& b, std::vector<float>& pred, const ModelSpec& spec,
                           const FramePoints& mirrored, const std::vector<std::vector<int>>& perms,
                           std::vector<std::string>& alone) {
  const auto k = static_cast<std::size_t>(b.num_kp);
  for (std::size_t s = 0; s < static_cast<std::size_t>(b.size); ++s) {
    const auto it = mirrored.find(b.sources[s]);
    if (it == mirrored.end()) {
      alone.push_back(b.sources[s]);
      continue;
    }
    const std::vector<Eigen::Vector3d> plain = image_uvd(b, s, pred, spec), &m = it->second;
    const std::vector<int>& order = tod::closest_permutation(perms, m, plain);
    const Eigen::Vector3d origin(b.crop_origin[s * 3], b.crop_origin[s * 3 + 2], 0);
    for (std::size_t j = 0; j < k; ++j) {
      const Eigen::Vector3d mean = 0.5 * (plain[j] + m[static_cast<std::size_t>(order[j])]);
      const Eigen::Vector3d n = normalise_uvd(mean - origin, spec.crop_width, spec.crop_height);
      for (int c = 0; c < 3; ++c) pred[(s * k + j) * 3 + static_cast<std::size_t>(c)] = static_cast<float>(n[c]);
    }
  }
}

}  // namespace

EvalReport evaluate(Context& ctx, KeypointNetwork& model, const tod::Dataset& data, const TrainConfig& config,
                    int batch_size, const BatchCallback& progress, const EvalCrops& crops) {
  KP_REQUIRE(!(crops.mirror_average && crops.jittered), "evaluate: test-time mirroring scores centroid crops only");
  const auto perms = tod::symmetric_permutations(model.spec().num_kp, config.model.sym);
  const std::size_t passes = crops.mirror_average ? 2 : 1;
  EvalReport r;
  double ms = 0;
  std::size_t done = 0, samples = 0, total = 0;
  FramePoints mirrored;
  if (crops.mirror_average)
    for_each_batch(data, config, batch_size, crops, true, total, [&](const tod::HostBatch& b) {
      const std::vector<float> pred = forward_batch(ctx, model, b, ms);
      for (std::size_t s = 0; s < static_cast<std::size_t>(b.size); ++s) {
        auto& points = mirrored[b.sources[s]];
        for (const Eigen::Vector3d& p : image_uvd(b, s, pred, model.spec()))
          points.push_back(tod::mirror_uvd(p, config.model_camera.width));
      }
      done += static_cast<std::size_t>(b.size);
      if (progress) progress(done, passes * total);
    });
  r.dropped = for_each_batch(data, config, batch_size, crops, false, total, [&](const tod::HostBatch& b) {
    std::vector<float> pred = forward_batch(ctx, model, b, ms);
    if (crops.mirror_average) average_with_mirrored(b, pred, model.spec(), mirrored, perms, r.unmirrored);
    score_batch(b, pred, model.spec(), perms, r.keypoints);
    samples += static_cast<std::size_t>(b.size);
    done += static_cast<std::size_t>(b.size);
    if (progress) progress(done, passes * total);
  });
  if (progress) progress(passes * total, passes * total);
  r.ms_per_sample = samples ? ms / static_cast<double>(samples) : 0;
  finish_report(r);
  return r;
}

EvalReport evaluate_mean_baseline(const tod::Dataset& train, const tod::Dataset& data, const TrainConfig& config,
                                  int num_kp, const EvalCrops& crops) {
  ModelSpec spec = model_spec(config, num_kp);
  tod::LoaderOptions o;
  o.batch_size = 16;
  o.training = false;
  std::vector<double> mean(static_cast<std::size_t>(num_kp * 3));
  std::size_t count = 0;
  {
    tod::Loader l(train, config, o);
    while (auto b = l.next()) accumulate_targets(*b, spec.crop_width, spec.crop_height, mean, count);
  }
  KP_REQUIRE(count > 0, "baseline: no training sample");
  for (auto& m : mean) m /= static_cast<double>(count);
  const auto perms = tod::symmetric_permutations(num_kp, config.model.sym);
  EvalReport r;
  std::size_t total = 0;
  r.dropped = for_each_batch(data, config, 16, crops, false, total, [&](const tod::HostBatch& b) {
    std::vector<float> pred;
    for (int s = 0; s < b.size; ++s)
      for (double m : mean) pred.push_back(static_cast<float>(m));
    score_batch(b, pred, spec, perms, r.keypoints);
  });
  finish_report(r);
  return r;
}

nlohmann::json report_json(const EvalReport& r) {
  auto summary = [](const MetricSummary& m) {
    return nlohmann::json{{"samples", m.samples},
                          {"keypoints", m.keypoints},
                          {"mae_mm", m.mae_mm},
                          {"under_2cm", m.under_2cm},
                          {"auc_10cm", m.auc_10cm},
                          {"uv_mae_px", m.uv_px},
                          {"disparity_mae_px", m.disparity_px},
                          {"p90_mm", m.p90_mm},
                          {"p99_mm", m.p99_mm}};
  };
  std::vector<double> errors, per_keypoint;
  for (const auto& k : r.keypoints) errors.push_back(k.error_mm);
  for (const auto& m : r.per_keypoint) per_keypoint.push_back(m.mae_mm);
  nlohmann::json j{{"overall", summary(r.overall)},
                   {"keypoint_mae_mm", per_keypoint},
                   {"ms_per_sample", r.ms_per_sample},
                   {"dropped", r.dropped},
                   {"errors_mm", errors}};
  if (!r.unmirrored.empty()) j["unmirrored"] = r.unmirrored;
  for (const auto& [o, m] : r.objects) j["objects"][o] = summary(m);
  return j;
}

}  // namespace kp
