#include "engine/collective.h"

#include <chrono>

#include "core/error.h"
#include "engine/context.h"

namespace kp {

namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

void allreduce_sum(Collective& group, const Tensor& t, std::span<float> extra) {
  std::vector<float> v = t.download();
  const std::size_t n = v.size();
  v.insert(v.end(), extra.begin(), extra.end());
  group.allreduce_sum(v);
  std::copy(v.begin() + static_cast<std::ptrdiff_t>(n), v.end(), extra.begin());
  v.resize(n);
  t.upload(v);
}

GradientAverager::GradientAverager(Collective& group, std::vector<Parameter> params, std::size_t bucket_floats)
    : group_(group), params_(std::move(params)), bucket_(std::max<std::size_t>(1, bucket_floats)) {
  KP_REQUIRE(!params_.empty(), "GradientAverager: no parameters");
  for (const auto& p : params_) total_ += p.var->value.numel();
  flat_ = Tensor::empty(params_.front().var->value.ctx(), {total_});
  host_.resize(static_cast<std::size_t>(total_));
}

void GradientAverager::average() {
  Stream& stream = flat_.ctx().stream();
  stream.submit_and_wait();  // the backward pass, so that the exchange is timed alone
  const auto t0 = std::chrono::steady_clock::now();
  // A gradient absent in this pass is zero here and stays absent; the flat layout is fixed.
  std::int64_t at = 0;
  for (const auto& p : params_) {
    const std::int64_t n = p.var->value.numel();
    const VkDeviceSize dst = flat_.byte_offset() + static_cast<VkDeviceSize>(at) * 4;
    if (p.var->has_grad)
      stream.copy(p.var->grad.storage(), p.var->grad.byte_offset(), flat_.storage(), dst, p.var->grad.bytes());
    else
      stream.fill(flat_.storage(), dst, static_cast<VkDeviceSize>(n) * 4, 0);
    at += n;
  }
  host_ = flat_.download();
  // A one-value reduction first: the time until the slowest rank arrives is waiting, not reducing.
  const auto w0 = std::chrono::steady_clock::now();
  float arrive[1] = {0};
  group_.allreduce_sum(arrive);
  wait_ms_ = ms_since(w0);
  const auto r0 = std::chrono::steady_clock::now();
  for (std::size_t b = 0; b < host_.size(); b += bucket_)
    group_.allreduce_sum(std::span<float>(host_).subspan(b, std::min(bucket_, host_.size() - b)));
  reduce_ms_ = ms_since(r0);
  const float inv = 1.0f / static_cast<float>(group_.size());
  for (float& v : host_) v *= inv;
  flat_.upload(host_);
  at = 0;
  for (const auto& p : params_) {
    const std::int64_t n = p.var->value.numel();
    if (p.var->has_grad)
      stream.copy(flat_.storage(), flat_.byte_offset() + static_cast<VkDeviceSize>(at) * 4, p.var->grad.storage(),
                  p.var->grad.byte_offset(), p.var->grad.bytes());
    at += n;
  }
  exchange_ms_ = ms_since(t0);
}

}  // namespace kp
