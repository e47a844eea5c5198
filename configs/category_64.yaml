# The paper's category-level model: one model for a category (bottles, cups or mugs), trained on
# every instance but the held-out one, tested on that unseen instance; 64 channels, otherwise the
# instance config (configs/instance_48.yaml).
#
# What it reaches: the paper evaluates it on held-out instances of the real TOD, on a GPU, with
# errors above its instance-level ones (configs/instance_48.yaml). Not run to the end here: a 64-channel
# step costs about 1.8x a 48-channel one (22.6 against 12.7 GFLOP per sample), so on the 2-core
# CI machine under lavapipe 80k steps would take months; train it on a GPU:
#   keypose synth corpus --out corpus/ --objects mug --instances 6 --heldout-instances 1
#   keypose --device 0 train --config configs/category_64.yaml --split corpus/split.json --out model/
#   keypose eval --model model/best --split corpus/split.json --set test_instance
default_file: instance_48
model_params:
  num_filters: 64
