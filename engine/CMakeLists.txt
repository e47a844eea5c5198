# The Vulkan compute engine: context, memory, kernels, tensors, GPU ops, autograd, optimizers,
# layers. It knows nothing of keypoints and depends on core only (ref/ is the test-only library of
# CPU references).
add_library(keypose_engine STATIC
  autograd.cpp
  collective.cpp
  context.cpp
  device_info.cpp
  fault_injection.cpp
  functional.cpp
  kernel.cpp
  layers.cpp
  memory.cpp
  optim.cpp
  peak.cpp
  recording.cpp
  storage.cpp
  stream.cpp
  tensor.cpp
  tuning.cpp
  vk_check.cpp
  ops/batchnorm.cpp
  ops/concat.cpp
  ops/gather.cpp
  ops/conv2d.cpp
  ops/conv2d_tune.cpp
  ops/launch.cpp
  ops/points.cpp
  ops/pointwise.cpp
  ops/reduce.cpp
  ops/spatial.cpp
  ops/window.cpp
)
kp_include_root(keypose_engine engine)
target_link_libraries(keypose_engine PUBLIC keypose_core Vulkan::Vulkan Threads::Threads PRIVATE keypose_shaders)

# The CPU references of the ops (double precision), for the tests only: never in the shipped
# engine.
add_library(keypose_engine_ref STATIC
  ref/reference.cpp
  ref/conv2d_ref.cpp
  ref/batchnorm_ref.cpp
  ref/spatial_ref.cpp
  ref/gather_ref.cpp
  ref/optim_ref.cpp
  ref/points_ref.cpp
)
target_link_libraries(keypose_engine_ref PUBLIC keypose_engine)
