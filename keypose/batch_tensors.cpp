#include "keypose/batch_tensors.h"

namespace kp {

BatchTensors upload_batch(Context& ctx, const tod::HostBatch& b) {
  const std::int64_t n = b.size, k = b.num_kp, v = tod::kProjViews;
  BatchTensors t;
  t.images = Tensor::from(ctx, {n, 6, b.height, b.width}, b.images);
  t.uvd = Tensor::from(ctx, {n, k, 3}, b.uvd);
  t.visible = Tensor::from(ctx, {n, k}, b.visible);
  t.crop_to_camera = Tensor::from(ctx, {n, 4, 4}, b.crop_to_camera);
  t.to_world = Tensor::from(ctx, {n, 4, 4}, b.to_world);
  t.proj = Tensor::from(ctx, {n, v, 4, 4}, b.proj);
  t.proj_valid = Tensor::from(ctx, {n, v}, b.proj_valid);
  t.proj_uv = Tensor::from(ctx, {n, v, k, 2}, b.proj_uv);
  t.proj_visible = Tensor::from(ctx, {n, v, k}, b.proj_visible);
  t.points = upload_points_if_any(ctx, b);
  return t;
}

}  // namespace kp
