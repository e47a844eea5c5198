#include "keypose/loss.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace kp {

namespace {

double ramp(const std::vector<double>& steps, std::int64_t step) {
  const double a = steps.at(0), b = steps.at(1);
  if (b <= a) return step >= a ? 1.0 : 0.0;
  return std::clamp((static_cast<double>(step) - a) / (b - a), 0.0, 1.0);
}

Eigen::Matrix4d mat(const std::vector<float>& v, std::size_t at) {
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = v[at + static_cast<std::size_t>(i)];
  return m;
}

// Per sample and keypoint j (labelled keypoint perm[j]), a crop-sized map of f(r^2, visibility),
// r the pixel's distance from the keypoint: [n, K, h, w].
template <class F>
std::vector<float> keypoint_maps(const tod::HostBatch& b, const std::vector<int>& perm, int w, int h, F f) {
  const std::int64_t n = b.size, k = b.num_kp;
  std::vector<float> maps(static_cast<std::size_t>(n * k * h * w));
  for (std::int64_t s = 0; s < n; ++s)
    for (std::int64_t j = 0; j < k; ++j) {
      const auto src = static_cast<std::size_t>(s * k + perm[static_cast<std::size_t>(j)]);
      const double u0 = b.uvd[src * 3], v0 = b.uvd[src * 3 + 1], vis = b.visible[src];
      float* out = maps.data() + static_cast<std::size_t>((s * k + j) * h * w);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          out[y * w + x] = static_cast<float>(f((x - u0) * (x - u0) + (y - v0) * (y - v0), vis));
    }
  return maps;
}

}  // namespace

LossWeights loss_weights(const ModelConfig& m, std::int64_t step) {
  return {static_cast<float>(m.loss_kp * ramp(m.loss_kp_step, step)),
          static_cast<float>(m.loss_proj * ramp(m.loss_proj_step, step)), static_cast<float>(m.loss_prob),
          static_cast<float>(m.loss_find)};
}

Eigen::Vector3d normalise_uvd(const Eigen::Vector3d& p, int w, int h) {
  return {2.0 * p.x() / w - 1.0, 2.0 * p.y() / h - 1.0, p.z() / w};
}

Eigen::Vector3d pixel_uvd(const Eigen::Vector3d& n, int w, int h) {
  return {(n.x() + 1.0) * w / 2.0, (n.y() + 1.0) * h / 2.0, n.z() * w};
}

void accumulate_targets(const tod::HostBatch& b, int w, int h, std::vector<double>& sum, std::size_t& count) {
  sum.resize(static_cast<std::size_t>(b.num_kp * 3), 0.0);
  for (int s = 0; s < b.size; ++s) {
    if (!b.negative.empty() && b.negative[static_cast<std::size_t>(s)] > 0) continue;  // no object in it
    for (int j = 0; j < b.num_kp; ++j) {
      const std::size_t at = static_cast<std::size_t>(s * b.num_kp + j) * 3;
      const Eigen::Vector3d n = normalise_uvd({b.uvd[at], b.uvd[at + 1], b.uvd[at + 2]}, w, h);
      for (int c = 0; c < 3; ++c) sum[static_cast<std::size_t>(j * 3 + c)] += n[c];
    }
    ++count;
  }
}

LossTargets loss_targets(Context& ctx, const tod::HostBatch& b, const ModelSpec& spec,
                         const std::vector<std::vector<int>>& perms, double disparity_weight) {
  const std::int64_t n = b.size, k = b.num_kp, p = static_cast<std::int64_t>(perms.size()), v = tod::kProjViews;
  const int w = spec.crop_width, h = spec.crop_height;
  KP_REQUIRE(k == spec.num_kp, "loss: the batch has ", k, " keypoints, the model ", spec.num_kp);
  KP_REQUIRE(b.width == w && b.height == h, "loss: crops of ", b.width, "x", b.height, ", the model takes ", w, "x", h);
  KP_REQUIRE(p >= 1, "loss: no keypoint permutations");
  KP_REQUIRE(disparity_weight > 0, "loss: the disparity weight is ", disparity_weight, "; it must be positive");
  LossTargets t;
  t.n = n;
  t.perms = p;
  std::vector<float> uvd, uvd_w, maps, puv, pw;
  // Normalised crop uvd -> pixel crop uvd; and view (u, v) scaled by (2/W, 2/H).
  Eigen::Matrix4d to_px = Eigen::Matrix4d::Identity(), scale = Eigen::Matrix4d::Identity();
  to_px(0, 0) = w / 2.0;
  to_px(0, 3) = w / 2.0;
  to_px(1, 1) = h / 2.0;
  to_px(1, 3) = h / 2.0;
  to_px(2, 2) = w;
  scale(0, 0) = 2.0 / w;
  scale(1, 1) = 2.0 / h;
  for (std::int64_t s = 0; s < n; ++s) {
    const auto us = static_cast<std::size_t>(s);
    const Eigen::Matrix4d crop = mat(b.crop_to_camera, us * 16), world = mat(b.to_world, us * 16);
    int valid = 0;
    for (std::int64_t i = 0; i < v; ++i) valid += b.proj_valid[us * v + static_cast<std::size_t>(i)] > 0;
    for (std::int64_t i = 0; i < v; ++i) {
      const Eigen::Matrix4d m = scale * mat(b.proj, (us * v + static_cast<std::size_t>(i)) * 16) * world * crop * to_px;
      for (int e = 0; e < 16; ++e) maps.push_back(static_cast<float>(m(e / 4, e % 4)));
    }
    for (const auto& perm : perms) {
      for (std::int64_t j = 0; j < k; ++j) {
        const auto src = us * k + static_cast<std::size_t>(perm[static_cast<std::size_t>(j)]);
        const Eigen::Vector3d px(b.uvd[src * 3], b.uvd[src * 3 + 1], b.uvd[src * 3 + 2]);
        const Eigen::Vector3d nu = normalise_uvd(px, w, h);
        for (int c = 0; c < 3; ++c) {
          uvd.push_back(static_cast<float>(nu[c]));
          uvd_w.push_back(static_cast<float>(b.visible[src] * (c == 2 ? disparity_weight : 1.0)));
        }
      }
      for (std::int64_t i = 0; i < v; ++i) {
        const auto vi = us * v + static_cast<std::size_t>(i);
        for (std::int64_t j = 0; j < k; ++j) {
          const auto src = vi * k + static_cast<std::size_t>(perm[static_cast<std::size_t>(j)]);
          const float weight = valid ? b.proj_valid[vi] * b.proj_visible[src] / static_cast<float>(valid) : 0.0f;
          puv.push_back(static_cast<float>(2.0 * b.proj_uv[src * 2] / w));
          puv.push_back(static_cast<float>(2.0 * b.proj_uv[src * 2 + 1] / h));
          pw.push_back(weight);
          pw.push_back(weight);
        }
      }
    }
  }
  t.uvd = Tensor::from(ctx, {n * p, k * 3}, uvd);
  t.uvd_weight = Tensor::from(ctx, {n * p, k * 3}, uvd_w);
  t.proj_maps = Tensor::from(ctx, {n, v, 4, 4}, maps);
  t.proj_uv = Tensor::from(ctx, {n * p, v * k * 2}, puv);
  t.proj_weight = Tensor::from(ctx, {n * p, v * k * 2}, pw);
  if (!spec.regression) {
    for (const auto& perm : perms) {
      t.locality.push_back(Tensor::from(ctx, {n, k, h, w}, keypoint_maps(b, perm, w, h, [](double r2, double vis) {
                                          return vis * (1.0 - std::exp(-r2 / (2 * kLocalitySigma * kLocalitySigma)));
                                        })));
    }
  }
  if (spec.find_head) {
    // The finder's target: the object's mask, or a unit peak at the keypoints' centroid and
    // nothing in a crop away from the object.
    KP_REQUIRE(!spec.find_mask || b.mask.size() == static_cast<std::size_t>(n * h * w),
               "loss: the finder's mask target (find_target: mask) needs every sample's mask; the batch has ",
               b.mask.size() / static_cast<std::size_t>(h * w), " for ", n, " samples");
    std::vector<float> target = spec.find_mask ? b.mask : std::vector<float>(static_cast<std::size_t>(n * h * w), 0.0f);
    if (!spec.find_mask)
      for (std::int64_t s = 0; s < n; ++s) {
        if (!b.negative.empty() && b.negative[static_cast<std::size_t>(s)] > 0) continue;
        double cu = 0, cv = 0;
        for (std::int64_t j = 0; j < k; ++j) {
          cu += b.uvd[static_cast<std::size_t>(s * k + j) * 3] / static_cast<double>(k);
          cv += b.uvd[static_cast<std::size_t>(s * k + j) * 3 + 1] / static_cast<double>(k);
        }
        float* out = target.data() + static_cast<std::size_t>(s * h * w);
        for (int y = 0; y < h; ++y)
          for (int x = 0; x < w; ++x)
            out[y * w + x] = static_cast<float>(
                std::exp(-((x - cu) * (x - cu) + (y - cv) * (y - cv)) / (2 * kFindSigma * kFindSigma)));
      }
    t.find = Tensor::from(ctx, {n, h * w}, target);
    t.find_weight =
        Tensor::from(ctx, {n, h * w},
                     std::vector<float>(target.size(), static_cast<float>(1.0 / (2 * M_PI * kFindSigma * kFindSigma))));
  }
  return t;
}

namespace {
// sum over each row of weight * (a - b)^2, per row: [rows].
Var weighted_squares(Tape& tape, const Var& a, const Tensor& target, const Tensor& weight) {
  Var diff = fn::sub(tape, a, make_var(target));
  return fn::row_sum(tape, fn::mul(tape, fn::mul(tape, diff, diff), make_var(weight)), target.dim(1));
}
}  // namespace

Loss keypose_loss(Tape& tape, const NetworkOutput& out, const LossTargets& t, const LossWeights& w) {
  const Tensor& pred = out.uvd->value;
  KP_REQUIRE(pred.shape().rank() == 3 && pred.dim(0) == t.n, "loss: predictions ", pred.shape().str(), " for ", t.n,
             " samples");
  const std::int64_t n = t.n, p = t.perms, k = pred.dim(1);
  Loss l;
  // Keypoints: every sample's prediction against each permutation of its labels.
  Var flat = fn::reshape(tape, out.uvd, {n, k * 3});
  Var tiled = fn::reshape(tape, fn::tile(tape, flat, p), {n * p, k * 3});
  l.kp = weighted_squares(tape, tiled, t.uvd, t.uvd_weight);
  // Projection into the other views.
  const std::int64_t vk2 = t.proj_uv.dim(1);
  Var proj = fn::reshape(tape, fn::project_points(tape, t.proj_maps, out.uvd), {n, vk2});
  l.proj = weighted_squares(tape, fn::reshape(tape, fn::tile(tape, proj, p), {n * p, vk2}), t.proj_uv, t.proj_weight);
  l.per_sample = fn::add(tape, fn::scale(tape, l.kp, w.kp), fn::scale(tape, l.proj, w.proj));
  if (out.prob) {
    std::vector<Var> per_perm;
    for (const auto& map : t.locality)
      per_perm.push_back(
          fn::reshape(tape, fn::row_sum(tape, fn::expect_map(tape, out.prob, make_var(map)), k), {n, 1, 1, 1}));
    l.prob = fn::reshape(tape, p == 1 ? per_perm[0] : fn::concat_channels(tape, per_perm), {n * p});
    l.per_sample = fn::add(tape, l.per_sample, fn::scale(tape, l.prob, w.prob));
  }
  if (out.find) {
    KP_REQUIRE(t.find.defined(),
               "loss: the model gives the finder's map, the targets have none (a spec without find_head)");
    const Var term = weighted_squares(tape, fn::reshape(tape, out.find, {n, t.find.dim(1)}), t.find, t.find_weight);
    l.find = p == 1 ? term : fn::reshape(tape, fn::tile(tape, fn::reshape(tape, term, {n, 1}), p), {n * p});
    l.per_sample = fn::add(tape, l.per_sample, fn::scale(tape, l.find, w.find));
  }
  Var best = p == 1 ? l.per_sample : fn::row_min(tape, fn::reshape(tape, l.per_sample, {n, p}));
  l.total = fn::scale(tape, fn::sum(tape, best), 1.0f / static_cast<float>(n));
  return l;
}

LossTerms terms_at_best_order(std::int64_t perms, const std::vector<float>& per_sample, const std::vector<float>& kp,
                              const std::vector<float>& proj, const std::vector<float>& prob,
                              const std::vector<float>& find) {
  const std::size_t p = static_cast<std::size_t>(perms), rows = per_sample.size();
  KP_REQUIRE(p >= 1 && rows % p == 0 && kp.size() == rows && proj.size() == rows &&
                 (prob.empty() || prob.size() == rows) && (find.empty() || find.size() == rows),
             "loss terms: ", rows, " per-sample values for ", perms, " orders (keypoints ", kp.size(), ", projection ",
             proj.size(), ", locality ", prob.size(), ", finder ", find.size(), ")");
  LossTerms t;
  const std::size_t n = rows / p;
  if (n == 0) return t;
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t b = i * p;
    for (std::size_t q = i * p + 1; q < (i + 1) * p; ++q)
      if (per_sample[q] < per_sample[b]) b = q;
    t.kp += kp[b];
    t.proj += proj[b];
    if (!prob.empty()) t.prob += prob[b];
    if (!find.empty()) t.find += find[b];
  }
  for (double* v : {&t.kp, &t.proj, &t.prob, &t.find}) *v /= static_cast<double>(n);
  return t;
}

}  // namespace kp
