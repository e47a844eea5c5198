# tiny_find.yaml with the finder's map trained towards the object's mask (find_target: mask).
default_file: tiny_find
model_params:
  find_target: mask
