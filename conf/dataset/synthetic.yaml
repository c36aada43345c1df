# The project's own procedural teach-and-repeat world (embedded default: no downloads).
name: synthetic
loader:
  _target_: landmarks.data.synthetic.synthetic_dataset
  name: synthetic
  seed: 0
  n_places: 60
  n_traversals: 27          # the study's schedule: Saturday 04:00 .. Monday 08:00
  start_time: 1651291200.0   # Saturday 2022-04-30 04:00 UTC, night, as the study's map run
  interval_s: 7200.0         # a traversal every two hours
  width: 640
  height: 320
  hfov_deg: 70.0
  heading_std_deg: 5.0      # per-image camera heading offsets: the ground-truth shifts
  lateral_std_m: 0.25       # a repeat is never exactly on the taught pose: parallax
  along_std_m: 0.15
  closed: true              # a closed loop, so the navigation stage can drive laps through the same world
  map_traversal: 0          # the teach run; every other traversal is paired with it
# The temporal cut (study 4.3): the last 8 traversals (Sunday 18:00 .. Monday 08:00) are held out, never trained
# on. Against the 04:00 night map they hold both groups: daylight queries (Sunday 18:00, and Monday 06:00 and 08:00,
# after the study's own cut at Monday 05:00: cross-condition) and night queries (Sunday 20:00 .. Monday 04:00:
# same condition). pairs.csv labels each pair by its conditions (the world's sun: day / twilight / night).
split:
  _target_: landmarks.data.split.TemporalCut
  n_eval_traversals: 8
conditions: null            # the loader labels its images by the world's sun
calibration: null
# Masks are drawn (and the detector trained) on at most this many training images per fold, spread over places and
# traversals; every training image still serves as context (partner visits, next frames, visibility series).
max_train_images: 160
# Per-dataset overrides of mask-method parameters (merged into conf/method/<name>.yaml impl).
method_overrides: {}
