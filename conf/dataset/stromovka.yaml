# GRIEF stromovka: 101 places x summer/winter; map = summer (season_00), query = winter (season_01).
name: stromovka
loader:
  _target_: landmarks.data.loaders.load_seasons
  root: ../shared/data/stromovka   # relative paths are taken from the project root
  name: stromovka
  season_glob: "season_*"
  displacements_file: displacements.txt
  reference_season: 0
  start_time: 1404172800.0   # 2014-07-01; the source stores only the season order
  interval_s: 15724800.0     # seasons half a year (182 days) apart
split:
  _target_: landmarks.data.split.PlaceFolds
  n_folds: 2
# Condition labels: the season of each visit's time (the study's real sets: visits over months)
conditions:
  _target_: landmarks.data.conditions.SeasonConditions
calibration: null
# Masks and training use at most this many training images per fold (null: all).
max_train_images: 60        # per fold: keeps the four detectors' training short on 2 CPU cores (results/stromovka/timing.md)
# Per-dataset overrides of mask-method parameters (merged into conf/method/<name>.yaml impl).
method_overrides:
  # Two visits (summer, winter) give a visibility series of two samples: no period can be told apart, so the
  # band admits every period and Temporal keeps the features re-identified in both seasons (visibility > 0.5).
  temporal:
    reference: null            # each place's first visit
    min_visibility: 0.5
    longest_period: 31449600   # 364 days: two half-year samples
    shortest_period: 15724800  # 182 days
    period_min: 0
    period_max: 1.0e12
