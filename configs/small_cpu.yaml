# A small KeyPose for CPUs (lavapipe) and quick experiments: 16 channels, 5 dilated layers,
# 96x64 crops, the integral head. Trains in minutes on 2 cores; not for accuracy records.
batch_size: 8
steps: 400
learning_rate: [200, 400, 0.003, 0.001, 0.0003]
model_params:
  batchnorm: [0.99, 1.0e-5, False]
  num_filters: 16
  dilations: [1, 2, 4, 8, 16, 1]
  use_regress: False
  use_stereo: True
  crop: [96, 64, 30]
  loss_kp: 1.0
  loss_kp_step: [0, 20]
  loss_proj: 2.5
  loss_proj_step: [100, 200]
  loss_prob: 0.001
  loss_reg: 0.01
  sym: [0]
  rot: [5, 0, 0]
  occ_fraction: 0.2
  noise: 4.0
  gamma: [0.8, 1.2]
  blur: [1.0, 2.0]
  dither: 12
