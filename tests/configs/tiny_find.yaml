# The tiny model with the finder's head (keypose predict without a box): 4 steps teach its map
# nothing, so it peaks nowhere near the default --min-score.
default_file: tiny
model_params:
  loss_find: 1.0
  negative_crops: 0.5
