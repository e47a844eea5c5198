# The tiny model for a symmetric object (ablate's no_sym plumbing): the CLI corpus's cup has two
# keypoints, named here as a pair a turn swaps; no geometry is claimed, only that every variant is
# scored under this symmetry and the table splits the symmetric keypoints from the others.
default_file: tiny
model_params:
  sym: [0, 1]
