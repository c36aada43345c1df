# The whole sweep in one composition, for DVC: `dvc exp run` (hydra section of .dvc/config) and
# `python -m stages.params` compose this file into params.yaml, which dvc.yaml reads and tracks. The stages never
# compose it (they compose config.yaml with their own picks), so it adds no value of its own: it only places every
# option under a key of its own, so that each stage can track exactly the option it runs.
# Every dataset that composes without a command line (folders and rosbag need dataset.loader.root), every mask
# method and every aligner of conf/: tests/test_config.py checks the lists against the folders. A new conf file
# needs its line here (then `python -m stages.params`).
defaults:
  - config
  - dataset@datasets.synthetic: synthetic
  - dataset@datasets.planetarium: planetarium
  - dataset@datasets.stromovka: stromovka
  - method@methods.autodidact32: autodidact32
  - method@methods.autodidact64: autodidact64
  - method@methods.none: none
  - method@methods.optflow: optflow
  - method@methods.temporal: temporal
  - aligner@aligners.colour_hist: colour_hist
  - aligner@aligners.conv: conv
  - aligner@aligners.conv_colour: conv_colour
  - aligner@aligners.fused: fused
  - aligner@aligners.mean_colour: mean_colour
  - aligner@aligners.position: position
  - aligner@aligners.sift: sift
  - aligner@aligners.sift_masked: sift_masked
  - aligner@aligners.sift_study: sift_study
  - aligner@aligners.steered: steered
  - aligner@aligners.template: template
  # The run's one dataset is config.yaml's default: here every dataset has its key, and an interpolation into
  # `dataset.` (which would read the default's values under another dataset's key) fails instead.
  - override dataset: null
  - _self_
