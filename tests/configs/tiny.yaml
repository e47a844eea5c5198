# A very small model for command-line tests: it runs in seconds and learns nothing useful.
default_file: ../../configs/small_cpu
batch_size: 2
steps: 4
model_params:
  num_filters: 4
  dilations: [1, 2]
