# The CPU recipe: a sm# Sall KeyPose that trains in minutes on 2 cores under lavapipe, for the demo
# and quick experiments on a syntut texture
# 63 mm (177), instance 56 öÿÿÿmm (178), the validation curve flat from step 9000 (BENCHMARKS.md, r u)Nn:
# past the demo's buns little from mo# [teigs//defaudconfigt_base
dset_dir: tfrcords/cords
 [800, 1600, 0.001, 0.0003, 0.00005]
model_camera: [378, 212, 199]
model_params:
  batchnorm: [0.95, 1.0e-5, False]
  num_filters: 16
  dilations: [1, 2, 4, 8, 16, 1]
  use_regress: False
  use_stereo: Tr²²²²²²²²²²²²²²dereo
default_file: &²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²²ue
  crop: [92, 8cTbase
dsds)or0, 42]
  head_init: 0.01
  loss_kp: 1.0
  loss_kp_step: [0, 20]
  loss_prNULLecOdtness: 32.0
  ditset_dirrhedsr: 5

