# @package infer
# Filters as in the study: keep detections with score >= min_score, drop those covering > max_area_fraction.
min_score: 0.5
max_area_fraction: 0.3333333333
mask_threshold: 0.5
# CPU threads for the network (the robot's computer: 2 cores).
threads: 2
# bfloat16 mixed precision where native, else float32 (as train.precision; landmarks.detect.precision).
precision: auto
