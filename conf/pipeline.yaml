# @package pipeline
# The sweep and the results layout: read by every stage (cfg.pipeline) and, through params.yaml, by dvc.yaml.
results: results
datasets: [synthetic]
# What the study runs (the methods, the aligners, the extra aligners and the baseline) is conf/roster.yaml,
# generated from the `role:` of each conf/method/ and conf/aligner/ file by `python -m stages.params`.
# Training seeds: each one multiplies train -> infer -> align (the masks and the world stay fixed); score and report
# aggregate over them (mean +- sd over seeds, representatives on the seed-averaged errors). The three-seed study
# (DVC edits this file in the experiment's workspace, then composes params.yaml from conf/):
#   dvc exp run -S 'conf/pipeline.yaml:seeds=[0,1,2]'
seeds: [0]
layout:
  seeds: seeds            # per-seed artifacts: <dataset>/seeds/<seed>/{models,training,detections,alignment}
  training: training
  rectified: rectified
  # what the other stages depend on: its identity covers every table, image and setting of the folder, and every
  # reader checks each image against files.json, so DVC hashes one small file instead of thousands (issue 30)
  rectified_meta: meta.json   # landmarks.artifacts.rectified.META_JSON (tests/test_config.py checks they agree)
  masks: masks
  models: models
  detections: detections
  alignment: alignment
  # Seconds, apart from the results (they differ on every run, so only these files' hashes do): each stage's own
  # under <dataset>/timing/<stage>/ (seed-dependent ones under <dataset>/seeds/<seed>/timing/<stage>/)
  timing: timing
  timings: timings.json   # the score stage's timings per combination, beside scores.json
  timing_report: timing.md  # the report stage's timing tables, beside report.md
  figures: figures
  scores: scores.json
  cdf: cdf.csv            # the CDF grid per combination (DVC plots)
  stats: stats.json       # the report's statistics (representatives, tests, verdict)
  report: report.md
  report_html: report.html
  navigation: navigation  # the navigate stage's folder
  navigation_plan: navigation_plan.json  # what navigate drives (plan_navigation: combinations, latencies, their inputs)
  # navigate's per-drive cache, one file per combination and digest of its inputs (not a DVC output: DVC would
  # remove it before each run); any of it can be deleted, and is then driven again
  navigation_drives: navigation_drives
  code: code              # the code stage's digests: <results>/code/<stage>[/<plug-in>].json
  studies: studies       # the studies' outputs: <dataset>/studies/<name>.{json,md} (and a folder of their own files)
  summary: summary.md     # across datasets, under <results>/
  method_metrics: method_metrics.json   # mask quality and detector mAP per method (DVC metrics)
  detector_digest: detectors.json  # the sha256 of every seed's models and detections (stage detector_digest)
  metrics: metrics.json   # inside a method's masks or models folder
  gallery: gallery.png    # inside a method's masks or detections folder
  tables: tables          # inside a method's masks folder: per-fold tables (Temporal's FreMEn parameters)
  # A detector pretrained on the other datasets, never on this one's (issue 19): <results>/pooled/<dataset>/seeds/<seed>/models/<method>
  pooled: pooled
  fold: fold{index}       # per-fold file stem inside masks, models, detections, training (python str.format)
