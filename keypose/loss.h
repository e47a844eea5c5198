// The KeyPose training losses, on the device, per sample and per symmetric permutation of the
// keypoints, the minimum over permutations taken per sample (an object symmetric under swapping
// keypoints scores its best order):
//  - keypoints: sum over keypoints of the squared error of normalised (u, v, d), i.e. u scaled by
//    2/W, v by 2/H, d by 1/W, weighted by visibility (and the d term by disparity_weight, the
//    config's loss_disparity: 1 in the reference, whose 3D error is dominated by disparity);
//  - projection: the predicted keypoints taken to the world and into each of the first 5
//    proj_targets views, squared error of (u, v) with the same scaling, mean over the real views;
//  - locality (integral head): sum over pixels of p * (1 - exp(-r^2 / 2 sigma^2)), sigma 20 px,
//    r the distance to the labelled keypoint;
//  - the finder's (a model with the finder's head, loss_find > 0): sum over pixels of the squared
//    difference between the finder's map and a Gaussian of height 1 and sigma kFindSigma px at
//    the keypoints' centroid (where a crop is centred), each pixel weighing 1 / (2 pi sigma^2),
//    so that the peak counts as much as the rest of the crop; a crop away from the object
//    (negative_crops, every keypoint invisible) has it zero everywhere. With find_target: mask the
//    target is the object's mask in the crop instead (the same per-pixel weights, so that the
//    term grows with the object's area; zero in a twin's crop, and wherever the object is out of
//    an away crop). The same for every permutation (neither has an order);
// weighted by loss_kp, loss_proj, loss_prob and loss_find, the first two ramped in linearly over
// their [start, end] steps.
// (The L2 on conv kernels is the optimizer's weight decay.)
#pragma once

#include <vector>

#include "keypose/data/batch.h"
#include "keypose/model.h"

namespace kp {

struct LossWeights {
  float kp = 1, proj = 0, prob = 0, find = 0;
};
LossWeights loss_weights(const ModelConfig& m, std::int64_t step);

inline constexpr double kLocalitySigma = 20.0;
inline constexpr double kFindSigma = 8.0;  // the finder's peak, crop px

struct LossTargets {
  std::int64_t n = 0, perms = 1;
  Tensor uvd, uvd_weight;        // [n*P, K*3] normalised targets per permutation, visibility weights
  Tensor proj_maps;              // [n, 5, 4, 4]: normalised crop uvd -> scaled view (u, v) (homogeneous)
  Tensor proj_uv, proj_weight;   // [n*P, 5*K*2]
  std::vector<Tensor> locality;  // per permutation [n, K, H, W] (integral head only)
  Tensor find, find_weight;      // [n, H*W]: the finder's map's target and pixel weights (finder's head only)
};
// The finder's target (spec.find_head) is the batch's masks (HostBatch::mask) where spec.find_mask.
LossTargets loss_targets(Context& ctx, const tod::HostBatch& batch, const ModelSpec& spec,
                         const std::vector<std::vector<int>>& perms, double disparity_weight = 1.0);

struct Loss {
  Var total;           // [1]: mean over samples of the per-sample minimum
  Var kp, proj, prob;  // [n*P] unweighted terms (prob null without an integral head)
  Var find;            // [n*P] the finder's term (null without the finder's map)
  Var per_sample;      // [n*P] weighted sums
};
Loss keypose_loss(Tape& tape, const NetworkOutput& out, const LossTargets& t, const LossWeights& w);

// The mean over samples of each unweighted term at the sample's best order (the one `total` takes),
// from the downloaded [n*P] values (sample-major; prob and find empty where the model has none):
// what the progress line and the log report. The mean over every order would also count, for a
// symmetric object, the orders the loss does not take (for the loving cup, the swapped handles'
// error: a keypoint term of 0.4 under a total of 0.15).
struct LossTerms {
  double kp = 0, proj = 0, prob = 0, find = 0;
};
LossTerms terms_at_best_order(std::int64_t perms, const std::vector<float>& per_sample, const std::vector<float>& kp,
                              const std::vector<float>& proj, const std::vector<float>& prob,
                              const std::vector<float>& find);

// Adds the batch's normalised targets to sum [K * 3] and counts its samples (for mean targets).
void accumulate_targets(const tod::HostBatch& b, int w, int h, std::vector<double>& sum, std::size_t& count);

// Pixels <-> normalised units for a crop of width w and height h.
Eigen::Vector3d normalise_uvd(const Eigen::Vector3d& uvd_px, int w, int h);
Eigen::Vector3d pixel_uvd(const Eigen::Vector3d& uvd_n, int w, int h);

}  // namespace kp
