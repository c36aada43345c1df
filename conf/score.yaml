# @package score
# Catastrophic-failure threshold in pixels at score.reference_width (the study: 70 px at 320 wide).
failure_px: 70.0
reference_width: 320
# CDF grid (pixels at the reference width).
cdf_max_px: 150.0
cdf_step_px: 1.0
# Representatives: aligners whose F(failure_px) differ by at most this much are tied.
tie_tolerance: 0.0
alpha: 0.05
