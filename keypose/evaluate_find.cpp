#include "keypose/evaluate_find.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "core/order_statistics.h"
#include "keypose/data/image_io.h"
#include "keypose/data/model_camera.h"
#include "keypose/data/targets.h"

namespace kp {

namespace {

namespace fs = std::filesystem;

// One found crop's keypoints scored against the frame's labels in the model camera, in the
// keypoint order of the object's symmetries that fits best (as score_batch does).
void score_found(const std::string& source, const Prediction& p, const tod::FrameLabels& labels,
                 const tod::ModelCamera& mc, const std::vector<std::vector<int>>& perms,
                 std::vector<KeypointResult>& out) {
  const tod::FrameLabels model = tod::resize_labels(labels, mc);
  const tod::CameraModel& cam = model.kp_target.camera;
  add_best_order(perms, static_cast<int>(p.keypoints.size()), out, [&](int j, int label) {
    const tod::Keypoint& k = model.kp_target.keypoints[static_cast<std::size_t>(label)];
    KeypointResult r;
    r.source = source;
    r.predicted_uvd = p.keypoints[static_cast<std::size_t>(j)].uvd_model;
    r.true_uvd = {k.u, k.v, cam.fx * cam.baseline / k.z};
    r.predicted_xyz = p.keypoints[static_cast<std::size_t>(j)].xyz;
    r.true_xyz = labels.kp_target.camera_point(static_cast<std::size_t>(label));
    return r;
  });
}

// A pair the finder searches: a labelled frame (labels set) or an object-free one.
struct Searched {
  std::string source;
  const tod::Sequence* seq;
  const tod::Frame* frame;  // null: object-free
  fs::path left, right;
};

}  // namespace

FindReport evaluate_found(Context& ctx, KeyPoseModel& model, const tod::Dataset& data, const TrainConfig& config,
                          int batch_size, const FindOptions& options, const std::set<std::string>& skip,
                          const BatchCallback& progress) {
  KP_REQUIRE(batch_size >= 1, "evaluate: batch size ", batch_size, " must be 1 or more");
  const tod::ModelCamera& mc = config.model_camera;
  std::vector<Searched> all;
  for (const tod::Sequence& s : data.sequences) {
    const std::string prefix = s.object + "/" + s.name + "/";
    for (const tod::Frame& f : s.frames)
      if (f.labelled && !skip.count(prefix + f.id)) all.push_back({prefix + f.id, &s, &f, f.left_image, f.right_image});
    const fs::path free = s.dir / tod::kObjectFreeFolder;
    if (!fs::is_directory(free)) continue;
    std::vector<fs::path> lefts;
    for (const auto& e : fs::directory_iterator(free)) {
      const std::string name = e.path().filename().string();
      if (name.size() > 6 && name.substr(name.size() - 6) == "_L.png") lefts.push_back(e.path());
    }
    std::sort(lefts.begin(), lefts.end());
    for (const fs::path& l : lefts) {
      const std::string stem = l.filename().string().substr(0, l.filename().string().size() - 6);
      const fs::path r = free / (stem + "_R.png");
      KP_REQUIRE(fs::exists(r), l.string(), ": its right image ", r.string(), " is missing");
      all.push_back({prefix + tod::kObjectFreeFolder + "/" + stem, &s, nullptr, l, r});
    }
  }
  KP_REQUIRE(!all.empty(), "evaluate: no frames to search");
  const auto perms = tod::symmetric_permutations(model.spec().num_kp, config.model.sym);
  FindReport r;
  double ms = 0;
  for (std::size_t first = 0; first < all.size(); first += static_cast<std::size_t>(batch_size)) {
    const std::size_t n = std::min(all.size() - first, static_cast<std::size_t>(batch_size));
    std::vector<PredictRequest> pairs;
    for (std::size_t i = first; i < first + n; ++i)
      pairs.push_back({read_image(all[i].left, ImageMode::color, "the left image"),
                       read_image(all[i].right, ImageMode::color, "the right image"), all[i].seq->params.camera,
                       Eigen::Vector2d::Zero()});
    const std::vector<PairFinding> found =
        find_and_predict(ctx, model, mc, pairs, options, config.model.sym, nullptr, nullptr, false);
    for (std::size_t b = 0; b < n; ++b) {
      const Searched& s = all[first + b];
      const PairFinding& f = found[b];
      ms += f.search.device_ms;
      (s.frame ? r.scores : r.object_free_scores).push_back(f.search.best.score);
      if (!s.frame) {
        ++r.object_free;
        if (!f.search.found.empty()) r.false_finds.push_back(s.source);
        continue;
      }
      ++r.frames;
      if (f.search.found.empty()) {
        r.missed.push_back(s.source);
        continue;
      }
      const Eigen::Vector2d c = s.frame->left.kp_target.centroid();
      const tod::ResizePlan& plan = f.search.plan;
      const Eigen::Vector2d labelled(plan.u(c.x()), plan.v(c.y()));
      r.center_px.push_back((f.search.found.front().center_model - labelled).norm());
      r.peak_px.push_back((f.search.found.front().peak_model - labelled).norm());
      score_found(s.source, f.predictions.front(), s.frame->left, mc, perms, r.eval.keypoints);
    }
    if (progress) progress(first + n, all.size());
  }
  finish_report(r.eval);
  const auto within_10px = [](const std::vector<double>& d) {
    return d.empty() ? 0.0
                     : static_cast<double>(std::count_if(d.begin(), d.end(), [](double x) { return x <= 10; })) /
                           static_cast<double>(d.size());
  };
  r.center_median_px = quantile(r.center_px, 0.5);
  r.center_p95_px = quantile(r.center_px, 0.95);
  r.within_10px = within_10px(r.center_px);
  r.peak_median_px = quantile(r.peak_px, 0.5);
  r.peak_within_10px = within_10px(r.peak_px);
  r.ms_per_frame = ms / static_cast<double>(all.size());
  r.eval.ms_per_sample = r.ms_per_frame;
  return r;
}

nlohmann::json find_report_json(const FindReport& r) {
  nlohmann::json j = report_json(r.eval);
  j["finder"] = {{"frames", r.frames},
                 {"found", r.frames - static_cast<int>(r.missed.size())},
                 {"found_share", r.found_share()},
                 {"missed", r.missed},
                 {"center_median_px", r.center_median_px},
                 {"center_p95_px", r.center_p95_px},
                 {"within_10px", r.within_10px},
                 {"peak_median_px", r.peak_median_px},
                 {"peak_within_10px", r.peak_within_10px},
                 {"object_free_frames", r.object_free},
                 {"false_finds", r.false_finds.size()},
                 {"false_find_share", r.false_find_share()},
                 {"false_found", r.false_finds},
                 {"scores", r.scores},
                 {"object_free_scores", r.object_free_scores},
                 {"search_ms_per_frame", r.ms_per_frame}};
  return j;
}

}  // namespace kp
