# Temporal: landmarks from temporal stability, FreMEn models of feature visibility over visits (study 3.1.3).
# Periods in seconds; the band suits hourly-to-daily data (the synthetic world). Real sets with monthly or
# seasonal visits set their own band in conf/dataset/<name>.yaml (method_overrides.temporal).
# The refinement is conf/method/refine/default.yaml's with a smaller closing radius.
defaults:
  - refine@impl.refine: default
  - _self_
name: temporal
label: TM
impl:
  _target_: landmarks.masks.temporal.TemporalMasks
  detector: sift
  n_features: 1500          # more candidates: most do not survive the day-night change
  ratio: 0.8
  max_dy: 10
  reference: 4              # tracked traversal: the synthetic default's first at noon, Saturday 12:00 on the study's
                            # schedule (conf/dataset/synthetic.yaml; traversal 0, 04:00, is dark
                            # and has few features to track); null: each place's first (docs/tuning/README.md)
  min_visibility: 0.1
  longest_period: 86400
  shortest_period: 3600
  order: 2
  period_min: 12600         # 3.5 h
  period_max: 86400         # 24 h. The study caps at 12 h (43200), which keeps only noise in the synthetic world,
                            # whose one periodic process is the day-night cycle (docs/tuning/README.md)
  square: 40
  keep_top: 1.0
  refine:
    radius: 6               # close the gaps between neighbouring squares (tuned on synthetic, docs/tuning)
