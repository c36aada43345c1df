# @package _global_
# `make smoke`: the whole pipeline, rectify through report, on the tiny world in a few minutes
# (`python -m stages.<name> +experiment=smoke`). It checks that everything runs; its figures mean nothing.
defaults:
  - override /dataset: synthetic_tiny
rectify:
  width: 320
train:
  epochs: 1
  warmup_iters: 2
model:
  weights: null      # no ImageNet start: nothing to fetch
n_jobs: 1
