# The permutation loss's study (keypose ablate --variants full,no_sym): the ablation's base
# (ablation_cpu.yaml) for the loving cup (keypose synth corpus --objects loving_cup), whose two
# handle keypoints (2 and 3) a half turn about its axis swaps, as the paper's tree's two side
# keypoints. With sym the loss takes the better of the two orders; without it (no_sym) the
# labelled order is the only right answer for an object that looks the same either way, and the
# paper saw the two side keypoints collapse to the middle.
default_file: ablation_cpu
model_params:
  sym: [2, 3]
