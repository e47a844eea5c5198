#include "keypose/familiarity_frames.h"

#include "core/error.h"
#include "core/spread_evenly.h"

namespace kp {

std::vector<FrameFamiliarity> measure_frames(Context& ctx, KeyPoseModel& model, const tod::ModelCamera& mc,
                                             const std::vector<int>& sym, const tod::Dataset& data,
                                             std::size_t max_frames, int batch,
                                             const std::function<void(std::size_t, std::size_t)>& progress) {
  std::vector<std::pair<const tod::Sequence*, const tod::Frame*>> frames;
  for (const auto& s : data.sequences)
    for (const auto& f : s.frames)
      if (f.labelled && !f.left.kp_target.keypoints.empty()) frames.emplace_back(&s, &f);
  frames = spread_evenly(std::move(frames), max_frames);
  std::vector<FrameFamiliarity> out;
  const std::size_t step = static_cast<std::size_t>(std::max(1, batch));
  for (std::size_t first = 0; first < frames.size(); first += step) {
    std::vector<PredictRequest> reqs;
    std::vector<std::string> sources;
    for (std::size_t i = first; i < std::min(frames.size(), first + step); ++i) {
      const auto& [s, f] = frames[i];
      const tod::StereoImages im = tod::load_images(*s, *f);
      PredictRequest r{im.left, im.right, s->params.camera, f->left.kp_target.centroid()};
      if (!crop_fits(mc, model.spec(), r)) continue;
      reqs.push_back(std::move(r));
      sources.push_back(s->object + "/" + s->name + "/" + f->id);
    }
    if (!reqs.empty()) {
      TwoWayPredictions two = predict_two_ways(ctx, model, mc, reqs, sym);
      for (std::size_t i = 0; i < reqs.size(); ++i) out.push_back({sources[i], std::move(two.measures[i])});
    }
    if (progress) progress(std::min(frames.size(), first + step), frames.size());
  }
  return out;
}

FamiliarityModel calibrate_familiarity(Context& ctx, KeyPoseModel& model, const tod::ModelCamera& mc,
                                       const std::vector<int>& sym, const tod::Dataset& training, std::int64_t step,
                                       int batch, const std::function<void(std::size_t, std::size_t)>& progress) {
  constexpr std::size_t kMaxFrames = 512;
  const std::vector<FrameFamiliarity> frames =
      measure_frames(ctx, model, mc, sym, training, kMaxFrames, batch, progress);
  std::vector<FamiliarityMeasure> measures;
  for (const auto& f : frames) measures.push_back(f.measure);
  return FamiliarityModel::fit(measures,
                               detail::concat(measures.size(), " training frames at their labelled centroids"), step);
}

}  // namespace kp
