# GRIEF planetarium: 5 places x 12 monthly visits, every pair of visits of a place is an evaluation pair (330).
name: planetarium
loader:
  _target_: landmarks.data.loaders.load_visits_table
  root: ../shared/data/planetarium   # relative paths are taken from the project root
  name: planetarium
  image_pattern: "images/{visit:02d}{place:02d}.png"
  shifts_file: ground_truth/angles.txt
  start_time: 1252368000.0   # 2009-09-08; the source stores only the visit order
  interval_s: 2592000.0      # visits one month (30 days) apart
# Every visit is also a query, so training uses the other places: two contiguous folds of places.
split:
  _target_: landmarks.data.split.PlaceFolds
  n_folds: 2
# Condition labels: the season of each visit's time (the study's real sets: visits over months)
conditions:
  _target_: landmarks.data.conditions.SeasonConditions
calibration: null
# Masks and training use at most this many training images per fold (null: all).
max_train_images: null
# Per-dataset overrides of mask-method parameters (merged into conf/method/<name>.yaml impl).
method_overrides:
  # Visits are a month apart over a year: FreMEn resolves periods from 2 months (twice the sampling interval) to
  # the 360-day span; keep features whose longest period is 2-6 months (slow, non-yearly appearance change),
  # the monthly analogue of the study's 3.5-12 h band for hourly data.
  temporal:
    reference: null            # each place's first visit
    longest_period: 31104000   # 360 days
    shortest_period: 5184000   # 60 days
    period_min: 5184000        # 60 days
    period_max: 15552000       # 180 days
