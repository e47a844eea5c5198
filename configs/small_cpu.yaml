# The CPU recipe: a small KeyPose that trains in minutes on 2 cores under lavapipe, for the demo
# and quick experiments on a synthetic corpus (keypose synth corpus). 16 channels, 6 dilated
# layers, the integral head.
#
# Geometry. The model camera is the paper's at half resolution (378x212, fx 200): a 96x80 crop
# covers what 192x160 covers at fx 400. The corpus's robot paths (0.35-1.05 m from the keypoints)
# give disparities of 23-66 px at fx 200 (5-95 %: 24-60); the right crop's offset of 42 centres that
# range, so the shift the network must match is at most +-24 px, inside its +-32 px receptive
# field, and both crops hold the whole bottle at either end (`keypose data inspect CORPUS --show
# OUT.png --config configs/small_cpu.yaml` draws the crops). Dither 5 px, not the reference's 20
# (at twice this resolution): with 10 the held-out image error stayed at the baseline's (3.36
# against 3.29 px), with 5 it fell to 2.1 px and the 3D error from 77 to 66 mm (BENCHMARKS.md).
#
# Schedule. No projection loss: at this budget (under 3k steps) it only adds noise, and switched
# on at steps 100-200 it sent the held-out error to 300-2500 mm before recovering (BENCHMARKS.md,
# "Accuracy"). head_init 0.01 starts the predictions at the mean target; a constant learning rate
# of 0.001 to step 1200, then a linear decay (0.003 diverged on the corpus); batch-norm momentum
# 0.95 so the running statistics that validation uses follow a short run. 2400 steps: against
# 1600 (the same schedule, scaled) they took the demo's held-out texture from 46 to 36 mm and the
# held-out instance from 38 to 34 mm at seed 1, and the validation error still falls at the end,
# so more steps (with both of the schedule's step counts scaled alike) buy more accuracy.
#
# Loss: the disparity term weighs 8 times the reference's (loss_disparity: 8; the reference's
# (d/W)^2 counts a pixel of disparity a quarter of a pixel of u, yet at these depths one pixel of
# disparity is about 20 mm of depth and one of u about 3.5 mm). On the demo's corpus it took the
# held-out texture from 52 to 43 mm and the held-out instance from 45 to 35 mm (seed 2: 56 -> 48
# and 46 -> 37 mm); weights 4 and 16 did the same within noise (BENCHMARKS.md, "Accuracy", runs
# O-Q and the seeds).
#
# Augmentation: the reference's operations and order (keypose/data/augment.h). Deviations, for
# this budget: blur sigma 0.5-1.0 px instead of 1-4 (half the resolution, and the corpus already
# renders lens blur 0.35-1 px); occluders up to half the reference's size (occ_fraction 0.1).
# Mirroring on (the reference's swap and flip; its published configs do not set it): over seeds
# 1-3 it took the held-out texture from 35.7, 37.2, 47.9 to 32.0, 36.3, 42.2 mm and the held-out
# instance from 33.6, 31.1, 41.2 to 31.2, 31.8, 36.7 mm, through the disparity error, at a cost
# of about 0.4 px of image error (held-out texture 2.04 -> 2.44 px on average; baseline 3.25).
#
# What it reaches, on the demo's corpus (keypose demo; BENCHMARKS.md, "Accuracy"), in 13 minutes of
# training at 20-28 samples/s on 2 cores under lavapipe (the whole demo 15.5): held-out
# textures 3D MAE 32 mm at the demo's seed, 32-42 mm over three seeds (the predict-the-mean
# baseline 184 mm), disparity error 1.6 px (10.0), image error 2.4 px (3.3); held-out instance
# 31 mm, 31-37 over the seeds (180), 1.5 px (10.0), 2.6 px (3.7). Stretched to 7000 steps
# (learning_rate [3500, 7000, ...]) on a 6-bottle, 60-texture corpus, 44 minutes: held-out texture
# 25.6 mm (177), instance 24.5 mm (178), the validation curve still falling (BENCHMARKS.md, run R).
# Stretched to 13000 steps ([6500, 13000, ...]) on that corpus, 1 h 24 min: 22.7 and 22.8 mm; 4000
# more at the last rate (--resume --steps 17000), 1 h 49 min in all: 22.1 and 22.2 mm, validation
# flat at 18.3-20.2 mm from step 11000 (run S): more steps of this recipe will not buy much more.
# Test-time mirroring (keypose eval/predict --mirror-average, twice the forward passes) takes that
# model to 19.2 and 19.4 mm. On a 150-texture corpus (136 training textures, seed 3), 17000 steps
# in one run, 1 h 39 min: 18.2 mm on 8 held-out textures, 20.5 mm on the held-out instance (15.8 and
# 17.9 mirrored; baseline 179-181), validation flat from step 11000 (BENCHMARKS.md, run T).
batch_size: 8
steps: 2400
learning_rate: [1200, 2400, 0.001, 0.0003, 0.00005]
model_camera: [378, 212, 200]
model_params:
  batchnorm: [0.95, 1.0e-5, False]
  num_filters: 16
  dilations: [1, 2, 4, 8, 16, 1]
  use_regress: False
  use_stereo: True
  crop: [96, 80, 42]
  head_init: 0.01
  loss_kp: 1.0
  loss_kp_step: [0, 20]
  loss_proj: 0.0
  loss_proj_step: [5000, 10000]
  loss_prob: 0.001
  loss_reg: 0.01
  loss_disparity: 8.0
  sym: [0]
  rot: [5, 0, 0]
  occ_fraction: 0.1
  noise: 4.0
  gamma: [0.8, 1.2]
  blur: [0.5, 1.0]
  hue: 0.1
  saturation: [0.6, 1.2]
  contrast: [0.7, 1.2]
  brightness: 32.0
  dither: 5
  mirror: True
