#include "keypose/find.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/error.h"
#include "keypose/data/batch.h"
#include "keypose/data/crop.h"

namespace kp {

namespace {

// Pairs whose model images are larger than this go through the network a few at a time: the
// search pass holds two feature maps of the whole image per pair.
constexpr std::size_t kSearchBatch = 8;

// Per keypoint, the softmax over the search image and its summed-area tables (mass, mass * x,
// mass * y), so that any crop's share and centroid are four lookups.
class ProbabilityTables {
 public:
  ProbabilityTables(const float* logits, int k, int w, int h) : k_(k), w_(w), h_(h), p_(std::size_t(k) * w * h) {
    for (int j = 0; j < k; ++j) {
      const float* l = logits + std::size_t(j) * w * h;
      double* p = p_.data() + std::size_t(j) * w * h;
      const float top = *std::max_element(l, l + std::size_t(w) * h);
      double sum = 0;
      for (std::size_t i = 0; i < std::size_t(w) * h; ++i) sum += p[i] = std::exp(double(l[i]) - top);
      for (std::size_t i = 0; i < std::size_t(w) * h; ++i) p[i] /= sum;
    }
    rebuild();
  }

  double probability(int j, int x, int y) const { return p_[(std::size_t(j) * h_ + y) * w_ + x]; }
  // Keypoint j's probability in the rectangle [x0, x1) x [y0, y1) (clipped), and its centroid.
  double mass(int j, int x0, int y0, int x1, int y1, double* cx = nullptr, double* cy = nullptr) const {
    x0 = std::clamp(x0, 0, w_), x1 = std::clamp(x1, 0, w_), y0 = std::clamp(y0, 0, h_), y1 = std::clamp(y1, 0, h_);
    auto box = [&](int table) {
      const double* t = sat_.data() + (std::size_t(j) * 3 + table) * (w_ + 1) * (h_ + 1);
      auto at = [&](int x, int y) { return t[std::size_t(y) * (w_ + 1) + x]; };
      return at(x1, y1) - at(x0, y1) - at(x1, y0) + at(x0, y0);
    };
    const double m = box(0);
    if (cx && m > 0) *cx = box(1) / m;
    if (cy && m > 0) *cy = box(2) / m;
    return m;
  }
  // Takes a found object's probability away (FindOptions::all).
  void clear(int x0, int y0, int x1, int y1) {
    for (int j = 0; j < k_; ++j)
      for (int y = std::max(y0, 0); y < std::min(y1, h_); ++y)
        for (int x = std::max(x0, 0); x < std::min(x1, w_); ++x) p_[(std::size_t(j) * h_ + y) * w_ + x] = 0;
    rebuild();
  }

 private:
  void rebuild() {
    sat_.assign(std::size_t(k_) * 3 * (w_ + 1) * (h_ + 1), 0.0);
    for (int j = 0; j < k_; ++j)
      for (int table = 0; table < 3; ++table) {
        double* t = sat_.data() + (std::size_t(j) * 3 + table) * (w_ + 1) * (h_ + 1);
        for (int y = 0; y < h_; ++y)
          for (int x = 0; x < w_; ++x) {
            const double p = probability(j, x, y), v = table == 0 ? p : table == 1 ? p * x : p * y;
            t[std::size_t(y + 1) * (w_ + 1) + x + 1] = v + t[std::size_t(y) * (w_ + 1) + x + 1] +
                                                       t[std::size_t(y + 1) * (w_ + 1) + x] -
                                                       t[std::size_t(y) * (w_ + 1) + x];
          }
      }
  }

  int k_, w_, h_;
  std::vector<double> p_, sat_;
};

}  // namespace

PairSearch search_logits(const float* logits, int k, int sw, int sh, const ModelSpec& spec, int image_width,
                         const FindOptions& options) {
  KP_REQUIRE(options.min_score >= 0 && options.min_score <= 1, "find: the minimum score ", options.min_score,
             " must be a share, 0..1");
  KP_REQUIRE(options.max_objects >= 1, "find: at most ", options.max_objects, " objects: need 1 or more");
  const int offset = spec.crop_offset;
  KP_REQUIRE(sw == image_width - offset, "find: a search image ", sw, " px wide for a ", image_width,
             " px model image with a ", offset, " px crop offset");
  ProbabilityTables tables(logits, k, sw, sh);
  PairSearch out;
  out.heat = cv::Mat::zeros(sh, image_width, CV_32F);
  for (int y = 0; y < sh; ++y)
    for (int x = 0; x < sw; ++x) {
      double s = 0;
      for (int j = 0; j < k; ++j) s += tables.probability(j, x, y);
      out.heat.at<float>(y, x + offset) = static_cast<float>(s);
    }

  const tod::CropSpec cs{spec.crop_width, spec.crop_height, offset, 0};
  // Whole-pixel centres only, so that no rounding takes a found crop over the image's edge.
  tod::CentreRange range = tod::crop_centre_range(cs, image_width, sh, 0);
  range = {std::ceil(range.u_min), std::floor(range.u_max), std::ceil(range.v_min), std::floor(range.v_max)};
  KP_REQUIRE(range.u_min <= range.u_max && range.v_min <= range.v_max, "find: the ", image_width, "x", sh,
             " model image holds no ", spec.crop_width, "x", spec.crop_height, " crop");
  // The search image's rectangle of the crop centred (as predict centres) at u, v of the model image.
  auto window = [&](double u, double v, int& x0, int& y0, int& x1, int& y1) {
    const tod::CropWindow c = tod::crop_window(u, v, cs);
    x0 = c.left_x - offset, y0 = c.top, x1 = x0 + c.width, y1 = y0 + c.height;
  };
  auto score_at = [&](double u, double v) {
    int x0, y0, x1, y1;
    window(u, v, x0, y0, x1, y1);
    double s = 0;
    for (int j = 0; j < k; ++j) s += tables.mass(j, x0, y0, x1, y1);
    return s / k;
  };
  for (int n = 0; n < options.max_objects; ++n) {
    // The best crop on the whole-pixel grid of centres, then mean-shift to the keypoints' centroid.
    double best = -1, bu = range.u_min, bv = range.v_min;
    for (int v = static_cast<int>(range.v_min); v <= static_cast<int>(range.v_max); ++v)
      for (int u = static_cast<int>(range.u_min); u <= static_cast<int>(range.u_max); ++u)
        if (const double s = score_at(u, v); s > best) best = s, bu = u, bv = v;
    for (int step = 0; step < 10; ++step) {
      int x0, y0, x1, y1;
      window(bu, bv, x0, y0, x1, y1);
      double su = 0, sv = 0, weight = 0;
      for (int j = 0; j < k; ++j) {
        double cx = 0, cy = 0;
        const double m = tables.mass(j, x0, y0, x1, y1, &cx, &cy);
        if (m <= 0) continue;
        su += (cx + offset) / k, sv += cy / k, weight += 1.0 / k;
      }
      if (weight <= 0) break;
      const double nu = std::clamp(su / weight, range.u_min, range.u_max),
                   nv = std::clamp(sv / weight, range.v_min, range.v_max);
      const bool still = std::hypot(nu - bu, nv - bv) < 0.25;
      bu = nu, bv = nv;
      if (still) break;
    }
    FoundObject f;
    f.center_model = {bu, bv};
    f.score = score_at(bu, bv);
    if (n == 0) out.best = f;
    if (f.score < options.min_score) break;
    out.found.push_back(f);
    if (!options.all) break;
    int x0, y0, x1, y1;
    window(bu, bv, x0, y0, x1, y1);
    tables.clear(x0, y0, x1, y1);
  }
  return out;
}

std::vector<PairSearch> search_pairs(Context& ctx, KeyPoseModel& model, const tod::ModelCamera& mc,
                                     std::span<const PredictRequest> pairs, const FindOptions& options) {
  const ModelSpec& spec = model.spec();
  const int offset = spec.crop_offset, k = spec.num_kp;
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
      // The search shape's fastest kernels, timed once and kept in the tuning cache (the
      // trainer tunes the crops' shapes only; bench find measures both).
      model.tune_at(ctx, static_cast<std::int64_t>(n), h, sw, false);
      Tape tape;
      tape.set_enabled(false);
      ctx.flush();
      const bool was = ctx.stream().profiling();
      ctx.stream().set_profiling(true);
      const Var logits =
          model.search_logits(tape, make_var(Tensor::from(ctx, {static_cast<std::int64_t>(n), 6, h, sw}, planes)));
      const std::vector<float> got = logits->value.download();
      const double device_ms = ctx.stream().last_device_ms();
      ctx.stream().set_profiling(was);
      for (std::size_t b = 0; b < n; ++b) {
        const std::size_t i = members[first + b];
        PairSearch s = search_logits(got.data() + b * std::size_t(k) * sw * h, k, sw, h, spec, w, options);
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
  std::vector<std::size_t> of;  // the pair each crop belongs to
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    for (const FoundObject& f : searches[i].found) {
      PredictRequest r{pairs[i].left, pairs[i].right, pairs[i].camera, f.center};
      crops.push_back(std::move(r));
      of.push_back(i);
    }
    out[i].search = std::move(searches[i]);
  }
  if (crops.empty()) return out;
  std::vector<Prediction> predictions =
      predict_batch_checked(ctx, model, mc, crops, sym, cad, familiarity, mirror_average);
  for (std::size_t c = 0; c < crops.size(); ++c) out[of[c]].predictions.push_back(std::move(predictions[c]));
  return out;
}

}  // namespace kp
