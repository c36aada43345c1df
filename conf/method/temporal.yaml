# Temporal: landmarks from temporal stability, FreMEn models of feature visibility over visits (study 3.1.3).
# Periods in seconds; the band suits hourly-to-daily data (the synthetic world). Real sets with monthly or
# seasonal visits set their own band in conf/dataset/<name>.yaml (method_overrides.temporal).
# The refinement is conf/method/refine/default.yaml's with a smaller closing radius.
defaults:
  - refine@impl.refine: default
  - _self_
name: temporal
role: study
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
  period_max: 43200         # 12 h: the study's band (longest selected period in [3.5 h, 12 h]: not the day-night
                            # cycle). The synthetic world's service van (a 6 h round) lies inside it; its shift cars,
                            # bins and the day-night cycle (24 h) outside. The 24 h band, for one stage:
                            #   +method=temporal method.impl.period_max=86400
                            # for every stage of the pipeline: +dataset.method_overrides.temporal.period_max=86400
                            # (docs/world.md; `python -m benchmarks.mask_quality` measures both)
  square: 40
  keep_top: 1.0
  refine:
    radius: 6               # close the gaps between neighbouring squares (tuned on synthetic, docs/tuning)
