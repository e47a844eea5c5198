# A small model that learns enough in 300 steps (about 20 s here) for its familiarity check to
# tell a blank pair from its held-out frames (tests/cli/familiarity.sh).
default_file: ../../configs/small_cpu
batch_size: 4
steps: 300
model_params:
  num_filters: 8
  dilations: [1, 2, 4, 1]
