# Temporal: landmarks from temporal stability, FreMEn models of feature visibility over visits (study 3.1.3).
# Periods in seconds; the band suits hourly-to-daily data (the synthetic world). Real sets with monthly or
# seasonal visits set their own band in conf/dataset/<name>.yaml (method_overrides.temporal).
name: temporal
label: TM
impl:
  _target_: landmarks.masks.temporal.TemporalMasks
  detector: sift
  n_features: 500
  ratio: 0.8
  max_dy: 10
  reference: null
  min_visibility: 0.1
  longest_period: 86400
  shortest_period: 3600
  order: 2
  period_min: 12600         # 3.5 h
  period_max: 43200         # 12 h
  square: 40
  keep_top: 1.0
  radius: 0
  min_area: 1500
  max_area_fraction: null
  grabcut_iterations: 3
  grabcut_band: 10
  seed: ${seed}
