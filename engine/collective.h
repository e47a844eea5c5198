// Data-parallel training: the processes ("ranks") that train one model together, and what the
// engine does with them. The engine knows only this interface; the implementation over MPI lives
// with the program that launches the job (apps/), so the engine builds and runs without MPI.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "engine/optim.h"

namespace kp {

class Collective {
 public:
  virtual ~Collective() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  // Sums `values` elementwise over all ranks, in place: every rank gets the same sums. Every rank
  // must call it with the same length at the same point of its program.
  virtual void allreduce_sum(std::span<float> values) = 0;
};

// Sums the tensor over the ranks in place: the host waits for the recorded work, downloads, sums,
// and uploads (ordered before what is recorded next). With `extra`, those host values (say a count)
// travel in the same message and come back summed.
void allreduce_sum(Collective& group, const Tensor& t, std::span<float> extra = {});

// Averages the parameters' gradients over the ranks between backward and the optimizer step,
// so every rank takes the same step. The gradients are gathered on the device into one flat
// tensor (recorded copies), downloaded in one transfer, summed in buckets of `bucket_floats` (a
// few large messages instead of one per tensor; also what bounds one message's size), uploaded
// scaled by 1/size and copied back. Parameters without a gradient in this pass must be the same
// on every rank (they are: the ranks run the same model on batches of one shape).
class GradientAverager {
 public:
  GradientAverager(Collective& group, std::vector<Parameter> params, std::size_t bucket_floats = std::size_t{1} << 20);
  void average();

  // Of the last average(): the host ms spent in the reduction itself (the messages), and in the
  // whole exchange (the gathering copies, the transfers and the reduction; not the backward pass,
  // which is submitted and waited for first).
  double last_reduce_ms() const { return reduce_ms_; }
  // ... and waiting for the slowest rank to finish its backward pass (load imbalance).
  double last_wait_ms() const { return wait_ms_; }
  double last_exchange_ms() const { return exchange_ms_; }
  std::int64_t floats() const { return total_; }

 private:
  Collective& group_;
  std::vector<Parameter> params_;
  std::size_t bucket_;
  std::int64_t total_ = 0;
  Tensor flat_;
  std::vector<float> host_;
  double reduce_ms_ = 0, exchange_ms_ = 0, wait_ms_ = 0;
};

}  // namespace kp
