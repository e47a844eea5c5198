#include "keypose/find.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "keypose/data/batch.h"
#include "keypose/data/crop.h"
#include "keypose/loss.h"

namespace kp {

namespace {

// Pairs whose model images are larger than this go through the network a few at a time: the
// search pass holds two feature maps of the whole image per pair.
constexpr std::size_t kSearchBatch = 8;

// Where a crop of `spec` can be centred in a model image of width x height: whole-pixel centres
// only, so that no rounding takes a found crop over the image's edge.
tod::CentreRange centre_range(const ModelSpec& spec, int width, int height) {
  const tod::CropSpec cs{spec.crop_width, spec.crop_height, spec.crop_offset, 0};
  tod::CentreRange r = tod::crop_centre_range(cs, width, height, 0);
  r = {std::ceil(r.u_min), std::floor(r.u_max), std::ceil(r.v_min), std::floor(r.v_max)};
  KP_REQUIRE(r.u_min <= r.u_max && r.v_min <= r.v_max, "find: the ", width, "x", height, " model image holds no ",
             spec.crop_width, "x", spec.crop_height, " crop");
  return r;
}

}  // namespace

ops::Window search_window(const ModelSpec& spec, int width, int height) {
  const tod::CentreRange r = centre_range(spec, width, height);
  return {static_cast<std::int64_t>(r.v_min), static_cast<std::int64_t>(r.u_min) - spec.crop_offset,
          static_cast<std::int64_t>(r.v_max - r.v_min) + 1, static_cast<std::int64_t>(r.u_max - r.u_min) + 1};
}

PairSearch search_map(const float* map, int sw, int sh, const ModelSpec& spec, int image_width,
                      const FindOptions& options, const std::optional<ops::Window>& window) {
  KP_REQUIRE(options.min_score >= 0 && options.min_score <= 1, "find: the minimum score ", options.min_score,
             " must be in 0..1 (the finder's map is 1 at an object's centre)");
  KP_REQUIRE(options.max_objects >= 1, "find: at most ", options.max_objects, " objects: need 1 or more");
  KP_REQUIRE(options.refine >= 0 && options.refine <= 8, "find: ", options.refine, " refinement steps: need 0..8");
  const int offset = spec.crop_offset;
  KP_REQUIRE(sw == image_width - offset, "find: a search image ", sw, " px wide for a ", image_width,
             " px model image with a ", offset, " px crop offset");
  const ops::Window given = window.value_or(ops::Window{0, 0, sh, sw});
  KP_REQUIRE(given.top >= 0 && given.left >= 0 && given.h >= 1 && given.w >= 1 && given.top + given.h <= sh &&
                 given.left + given.w <= sw,
             "find: the map's window ", given.h, "x", given.w, " at (", given.top, ", ", given.left,
             ") is not inside the ", sh, "x", sw, " search image");
  PairSearch out;
  out.heat = cv::Mat::zeros(sh, image_width, CV_32F);
  const cv::Mat left = out.heat(cv::Rect(offset, 0, sw, sh));  // the search image's pixels (x = u - offset)
  cv::Mat(static_cast<int>(given.h), static_cast<int>(given.w), CV_32F, const_cast<float*>(map))
      .copyTo(left(cv::Rect(static_cast<int>(given.left), static_cast<int>(given.top), static_cast<int>(given.w),
                            static_cast<int>(given.h))));

  const tod::CentreRange range = centre_range(spec, image_width, sh);
  // Where a crop can be centred, as search-image pixels; the rest is masked.
  const ops::Window centres = search_window(spec, image_width, sh);
  cv::Mat mask = cv::Mat::zeros(sh, sw, CV_8U);
  mask(cv::Rect(static_cast<int>(centres.left), static_cast<int>(centres.top), static_cast<int>(centres.w),
                static_cast<int>(centres.h)))
      .setTo(255);
  const double peak_radius = 2 * kFindSigma;  // the trained peak's shoulders, where its centre is measured
  const int clear_radius = std::max(static_cast<int>(3 * kFindSigma), std::min(spec.crop_width, spec.crop_height) / 4);
  for (int n = 0; n < options.max_objects; ++n) {
    double top = 0;
    cv::Point at;
    cv::minMaxLoc(left, nullptr, &top, nullptr, &at, mask);
    // The centre to sub-pixel: the centroid, weighted by the height over half the peak, of the
    // peak's upper half around the best pixel, or of a mask map's object (the pixels over half the
    // peak connected to it: the blob's centre, not its brightest pixel's).
    cv::Mat blob;
    if (spec.find_mask && top > 0) {
      cv::Mat above, labels;
      cv::compare(left, top / 2, above, cv::CMP_GE);
      above &= mask;
      cv::connectedComponents(above, labels, 8, CV_32S);
      blob = labels == labels.at<int>(at);
    }
    double su = 0, sv = 0, weight = 0;
    auto add = [&](int x, int y, double w) { su += w * x, sv += w * y, weight += w; };
    if (!blob.empty()) {
      for (int y = 0; y < sh; ++y)
        for (int x = 0; x < sw; ++x)
          if (blob.at<uchar>(y, x)) add(x, y, left.at<float>(y, x) - top / 2);
    } else {
      const int r = static_cast<int>(std::ceil(peak_radius));
      for (int y = std::max(0, at.y - r); y <= std::min(sh - 1, at.y + r); ++y)
        for (int x = std::max(0, at.x - r); x <= std::min(sw - 1, at.x + r); ++x) {
          const double w = left.at<float>(y, x) - top / 2;
          if (w > 0 && std::hypot(x - at.x, y - at.y) <= peak_radius) add(x, y, w);
        }
    }
    FoundObject f;
    const double u = weight > 0 ? su / weight : at.x, v = weight > 0 ? sv / weight : at.y;
    f.center_model = {std::clamp(u + offset, range.u_min, range.u_max), std::clamp(v, range.v_min, range.v_max)};
    f.peak_model = f.center_model;
    f.score = top;
    if (n == 0) out.best = f;
    if (f.score < options.min_score) break;
    out.found.push_back(f);
    if (!options.all) break;
    if (blob.empty()) {
      cv::circle(mask, at, clear_radius, cv::Scalar(0), cv::FILLED);
    } else {  // the object's whole blob and its surroundings
      cv::dilate(blob, blob,
                 cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * clear_radius + 1, 2 * clear_radius + 1)));
      mask.setTo(0, blob);
    }
    if (cv::countNonZero(mask) == 0) break;
  }
  return out;
}

std::vector<PairSearch> search_pairs(Context& ctx, KeyPoseModel& model, const tod::ModelCamera& mc,
                                     std::span<const PredictRequest> pairs, const FindOptions& options) {
  const ModelSpec& spec = model.spec();
  const int offset = spec.crop_offset;
  std::vector<PairSearch> out(pairs.size());
  std::vector<tod::ResizePlan> plans;
  for (const PredictRequest& p : pairs) {
    check_pair_images(p);
    plans.push_back(tod::plan_resize(p.camera, mc));
  }
  // Pairs by model image size, each group through the network a few at a time.
  std::map<std::pair<int, int>, std::vector<std::size_t>> groups;
  for (std::size_t i = 0; i < pairs.size(); ++i) groups[{plans[i].width, plans[i].height}].push_back(i);
  for (const auto& [size, members] : groups) {
    const int w = size.first, h = size.second, sw = w - offset;
    KP_REQUIRE(sw >= spec.crop_width && h >= spec.crop_height, "find: the model image (", w, "x", h,
               ") is too small for this model's ", spec.crop_width, "x", spec.crop_height, " crop and ", offset,
               " px offset");
    for (std::size_t first = 0; first < members.size(); first += kSearchBatch) {
      const std::size_t n = std::min(kSearchBatch, members.size() - first);
      const std::size_t plane = std::size_t(6) * sw * h;
      std::vector<float> planes(n * plane);
      for (std::size_t b = 0; b < n; ++b) {
        const PredictRequest& p = pairs[members[first + b]];
        const tod::ResizePlan& plan = plans[members[first + b]];
        const cv::Mat left = tod::resize_image(p.left, plan), right = tod::resize_image(p.right, plan);
        // Pixel x of the search image: the left image's x + offset beside the right image's x, as in a crop.
        tod::write_input_planes(left(cv::Rect(offset, 0, sw, h)), right(cv::Rect(0, 0, sw, h)),
                                planes.data() + b * plane);
      }
      // The map where a crop can be centred.
      const ops::Window where = search_window(spec, w, h);
      // The search shapes' fastest kernels, timed once and kept in the tuning cache (the trainer
      // tunes the crops' shapes only; bench find measures both).
      model.tune_search(ctx, static_cast<std::int64_t>(n), h, sw, where);
      Tape tape;
      tape.set_enabled(false);
      ctx.flush();
      const bool was = ctx.stream().profiling();
      ctx.stream().set_profiling(true);
      const Var map =
          model.search_map(tape, make_var(Tensor::from(ctx, {static_cast<std::int64_t>(n), 6, h, sw}, planes)), where);
      const std::vector<float> got = map->value.download();
      const double device_ms = ctx.stream().last_device_ms();
      ctx.stream().set_profiling(was);
      for (std::size_t b = 0; b < n; ++b) {
        const std::size_t i = members[first + b];
        PairSearch s = search_map(got.data() + b * std::size_t(where.h * where.w), sw, h, spec, w, options, where);
        const tod::ResizePlan& plan = plans[i];
        auto to_image = [&](FoundObject& f) {
          f.center = {plan.u_image(f.center_model.x()), plan.v_image(f.center_model.y())};
        };
        for (FoundObject& f : s.found) to_image(f);
        to_image(s.best);
        s.plan = plan;
        s.device_ms = device_ms / static_cast<double>(n);
        out[i] = std::move(s);
      }
    }
  }
  return out;
}

std::vector<PairFinding> find_and_predict(Context& ctx, KeyPoseModel& model, const tod::ModelCamera& mc,
                                          std::span<const PredictRequest> pairs, const FindOptions& options,
                                          const std::vector<int>& sym, const CadModel* cad,
                                          const FamiliarityModel* familiarity, bool mirror_average) {
  std::vector<PairFinding> out(pairs.size());
  std::vector<PairSearch> searches = search_pairs(ctx, model, mc, pairs, options);
  std::vector<PredictRequest> crops;
  std::vector<std::pair<std::size_t, std::size_t>> of;  // the pair and found object of each crop
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    for (std::size_t o = 0; o < searches[i].found.size(); ++o) {
      crops.push_back({pairs[i].left, pairs[i].right, pairs[i].camera, searches[i].found[o].center});
      of.emplace_back(i, o);
    }
    out[i].search = std::move(searches[i]);
  }
  if (crops.empty()) return out;
  std::vector<Prediction> predictions;
  for (int step = 0; step <= options.refine; ++step) {
    if (step > 0)  // the crop moved to the keypoints' centroid (the map's peak is coarser than they are)
      for (std::size_t c = 0; c < crops.size(); ++c) {
        Eigen::Vector2d m{0, 0};  // in the model image, where the crop must stay inside
        for (const KeypointPrediction& k : predictions[c].keypoints) m += k.uvd_model.head<2>();
        m /= static_cast<double>(predictions[c].keypoints.size());
        const tod::ResizePlan& plan = out[of[c].first].search.plan;
        const tod::CentreRange r = centre_range(model.spec(), plan.width, plan.height);
        crops[c].center = {plan.u_image(std::clamp(m.x(), r.u_min, r.u_max)),
                           plan.v_image(std::clamp(m.y(), r.v_min, r.v_max))};
      }
    predictions = predict_batch_checked(ctx, model, mc, crops, sym, cad, familiarity, mirror_average);
  }
  for (std::size_t c = 0; c < crops.size(); ++c) {
    PairFinding& f = out[of[c].first];
    FoundObject& found = f.search.found[of[c].second];
    found.center = crops[c].center;
    found.center_model = {f.search.plan.u(found.center.x()), f.search.plan.v(found.center.y())};
    f.predictions.push_back(std::move(predictions[c]));
  }
  return out;
}

}  // namespace kp
