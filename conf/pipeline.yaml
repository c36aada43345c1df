# @package pipeline
# The sweep and the results layout: read by dvc.yaml (`vars:`) and by every stage (cfg.pipeline).
results: results
datasets: [synthetic]
# The study's 4 mask methods x 7 aligners, plus the SIFT baseline: the 29 combinations.
methods: [autodidact32, autodidact64, optflow, temporal]
aligners: [template, conv, conv_colour, sift_masked, position, mean_colour, colour_hist]
# Beyond the study: scored like the others, listed apart so the 29 of the study's tables stay the same.
extra_aligners: [fused]
baseline:
  method: none
  aligner: sift
layout:
  rectified: rectified
  masks: masks
  models: models
  detections: detections
  alignment: alignment
  figures: figures
  scores: scores.json
  report: report.md
  method_metrics: method_metrics.json   # mask quality and detector mAP per method (DVC metrics)
