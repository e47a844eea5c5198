# The paper's RGB-D baseline (network: densefusion; keypose/densefusion.h) at the CPU recipe's
# budget, for the comparison of issue 38 (BENCHMARKS.md, "Against DenseFusion"): everything but the
# network and its input is small_cpu.yaml's (the corpus, model camera, 96x80 crop, batch 8, 2400
# steps, learning-rate schedule, keypoint loss with loss_disparity 8, augmentation with rotation
# and mirroring, which move the depth points with the images), so that the two differ in what
# they see and how they fuse it only. The colour trunk is KeyPose's (16 channels, dilations
# 1-16) on the left crop alone; the point layers are DenseFusion's at a quarter of its width
# (global_features 256: 16 -> 32, 128 -> 256 per point, 88 -> 160 -> 64 -> 32 in the head) and its
# 500 points per crop. Which depth it reads: sensor (NNNNNN_Dt.exr: the glass as a depth camera
# sees it, the background through it) here, opaque (NNNNNN_Do.exr) in densefusion_opaque_cpu.yaml.
# The corpus needs its registered depth: keypose synth corpus ... --registered-depth.
default_file: small_cpu
model_params:
  network: densefusion
  depth: sensor
  num_points: 500
  global_features: 256
