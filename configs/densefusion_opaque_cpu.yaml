# densefusion_cpu.yaml with the opaque twin's depth (NNNNNN_Do.exr): the paper's "DenseFusion with
# ground-truth depth", the object's true surface where the sensor sees glass.
default_file: densefusion_cpu
model_params:
  depth: opaque
