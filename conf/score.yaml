# @package score
# Catastrophic-failure threshold in pixels at score.reference_width (the study: 70 px at 320 wide).
failure_px: 70.0
reference_width: ${rectify.reference_width}   # the one value: conf/rectify.yaml
# CDF grid (pixels at the reference width).
cdf_max_px: 150.0
cdf_step_px: 1.0
# Representatives: aligners whose F(failure_px) differ by at most this much are tied.
tie_tolerance: 0.0
# Family-wise level of every family of tests (Šidák for meaningfulness, Holm for the paired tests).
alpha: 0.05
# The no-information reference: a constant estimate (what an undecided aligner returns), scored on every set.
reference:
  name: none-constant
  shift_px: 0.0
# The calibrated meaningfulness test: permutations of its place-block null (its smallest p is 1 / (1 + n)).
permutations: 1999
# Bootstrap intervals over places (mean error, failure rate, CDF bands, the verdict's difference); seeded.
bootstrap:
  resamples: 2000
  level: 0.95
  seed: 0
