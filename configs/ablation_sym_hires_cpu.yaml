# The permutation loss's study at twice the resolution (keypose ablate --config this --variants
# full,no_sym --no-real, on a loving-cup corpus rendered at 960x540: keypose synth corpus
# --objects loving_cup --width 960, the rest as the 480-wide corpus of BENCHMARKS.md). Why: at the
# CPU recipe's half resolution (fx 200) the cup's handles, glass tubes 11 mm thick, are 2-3 px
# wide, and the full model does not see which way they point: keypose eval's pair-by-direction
# table shows its predicted handles along one direction of their own whatever the cup's turn,
# at the spread (0.6) that is the best a direction-blind guess can do (BENCHMARKS.md, "The paper's
# ablations"). Here the paper's model camera (756x424, fx 400), crops of the same field of view in
# twice the pixels (192x160, the right crop 84 px to the left: the disparities double), dither
# 10 px (the recipe's 5 at half resolution), and one more dilated layer (32) so that the receptive
# field (+-64 px) covers the doubled disparity range (+-48 px), as the reference's max_dilation
# 32. Everything else as ablation_sym_cpu: 16 channels, 2400 steps of 8. Measured (seed 1): the
# full model stayed blind at this resolution too (direction error 39 / 43 degrees, spread 0.63 /
# 0.61), so the handles' size in pixels was not the cause (BENCHMARKS.md).
default_file: ablation_sym_cpu
model_camera: [756, 424, 400]
model_params:
  crop: [192, 160, 84]
  dither: 10
  dilations: [1, 2, 4, 8, 16, 32, 1]
