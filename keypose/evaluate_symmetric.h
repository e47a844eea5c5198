// How a model places the keypoints a symmetry of the object permutes (a loving cup's two handles,
// the paper's tree's two side keypoints): scored from an evaluation's keypoints (evaluate.h).
#pragma once

#include <vector>

#include "keypose/evaluate.h"

namespace kp {

// How far apart the predicted symmetric keypoints (sym, two or more) lie against the labelled ones:
// the summed pairwise 3D distances among them over every sample, predicted over labelled. 1: as
// far apart as labelled; 0: collapsed onto one point (the paper's symmetric keypoints without the
// permutation loss fall to the middle). Throws without two keypoints in sym.
double symmetric_spread(const EvalReport& r, const std::vector<int>& sym);

// A symmetric pair (sym: exactly two keypoints) by how it lies in the image: the samples binned by
// the direction of the labelled pair in the model image, folded to [0, 180) degrees since the pair
// has no order (0: side by side, 90: one above the other), `bins` equal bins. Why: a network must
// name one of two look-alike keypoints first, a choice that cannot vary continuously all the way
// round (a half turn brings the pair back swapped). A model that has learnt it turns its pair
// with the object (a low direction error in every bin); one blind to the object's turn keeps a
// direction of its own (the error least in one bin, greatest across it, 45 on average) at the
// same spread in every bin (2/pi under the permutation loss; BENCHMARKS.md, "The paper's
// ablations"); a break in a learnt choice would show as one bin of low spread and high error.
struct SymmetricBin {
  double from_deg = 0, to_deg = 0;
  int samples = 0;
  double spread = 0;       // as symmetric_spread, over the bin's samples (0 in an empty bin)
  double pair_mae_mm = 0;  // the two keypoints' mean 3D error (0 in an empty bin)
  // The mean angle between the predicted and the labelled pair's directions in the image, folded
  // to [0, 90] degrees: whether the prediction turns with the object (0) or keeps a direction of
  // its own (a direction unrelated to the labelled one averages 45).
  double direction_error_deg = 0;
};
std::vector<SymmetricBin> symmetric_by_direction(const EvalReport& r, const std::vector<int>& sym, int bins);

}  // namespace kp
