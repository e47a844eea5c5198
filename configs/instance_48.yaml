# The paper's instance-level model (KeyPose, CVPR 2020, and the reference's default_base.yaml):
# one model per object, trained on its 10 TOD textures minus the held-out ones; early-fusion
# stereo, 48 channels, the 14-layer dilated trunk, the regression head, 180x120 crops at the
# 756x424, fx 400 model camera, batch 32, 80k steps, the reference's augmentation.
#
# What it reaches: the paper reports 3D MAE 9.9 mm averaged over 15 objects on held-out textures
# of the real TOD (4-6 mm on its best objects), on a GPU. Not run to the end here: on the 2-core
# CI machine under lavapipe the 48-channel network trains at about 0.5-0.7 samples/s (BENCHMARKS.md,
# `keypose bench model --channels 48 --train`), so 80k steps at batch 32 would take about two
# months; the paper's Titan V ran 3 ms per sample forward. Train on a GPU:
#   keypose --device 0 train --config configs/instance_48.yaml --data ~/tod/bottle_0 --val ...
# or on a synthetic corpus: keypose synth corpus --out corpus/ --objects bottle, then
#   keypose train --config configs/instance_48.yaml --split corpus/split.json --out model/
batch_size: 32
steps: 80000
learning_rate: [20000, 70000, 0.001, 0.0005, 0.0005, 0.0001, 0.00001, 0.000005]
model_camera: [756, 424, 400]
model_params:
  batchnorm: [0.999, 1.0e-8, False]
  filter_size: 3
  num_filters: 48
  max_dilation: 32
  dilation_rep: 1
  use_regress: True
  use_stereo: True
  crop: [180, 120, 30]
  dither: 20.0
  loss_kp: 1.0
  loss_kp_step: [0, 200]
  loss_proj: 2.5
  loss_proj_step: [5000, 10000]
  loss_prob: 0.001
  loss_reg: 0.01
  sym: [0]
  # The reference's augmentation (inputs.py, utils.py): always one occluder, blur and noise per
  # image, colour jitter drawn separately for left and right.
  rot: [5, 0, 0]
  occ_fraction: 0.2
  noise: 4.0
  gamma: [0.8, 1.2]
  blur: [1.0, 4.0]
  hue: 0.1
  saturation: [0.6, 1.2]
  contrast: [0.7, 1.2]
  brightness: 32.0
