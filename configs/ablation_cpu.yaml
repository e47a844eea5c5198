# The ablation study's base (keypose ablate): the CPU recipe (small_cpu.yaml: 16 channels, early
# fusion, the integral head, 96x80 crops at a 378x212, fx 200 model camera, 2400 steps) with the
# one part it switches off switched on: the projection loss, so that the study's "no projection
# loss" column removes something. The reference's weight (2.5) and its place in the schedule:
# ramped in after the keypoints have converged (the reference ramps it over steps 5k-10k of its
# runs); here over steps 1200-1800, from the end of the constant learning rate into its decay.
# Switched on at steps 100-200 it sent the held-out error to thousands of mm (a few early
# predictions with a disparity near zero project to infinity in the other views; BENCHMARKS.md,
# "Accuracy", run A); by step 1200 the disparities are within a few pixels and head_init has kept
# the first predictions at the mean. Every variant of the study changes one part of this file.
default_file: small_cpu
model_params:
  loss_proj: 2.5
  loss_proj_step: [1200, 1800]
