# The RGB-D baseline at the tiny model's size (tiny.yaml), for command-line tests: 32 points per
# crop, every point layer a sixteenth of DenseFusion's width.
default_file: tiny
model_params:
  network: densefusion
  depth: sensor
  num_points: 32
  global_features: 64
