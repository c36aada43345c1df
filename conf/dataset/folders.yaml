# A user's own recordings (layout in README.md): `python -m stages.rectify dataset=folders dataset.loader.root=/data/run`.
# The results folder's name: the root folder's name unless given (dataset.name=...), so that two recordings never
# share (and silently replace) one results folder.
name: ${root_name:${dataset.loader.root}}
loader:
  _target_: landmarks.data.loaders.load_folders
  root: ???
  name: ${dataset.name}
  times_file: times.csv
  ground_truth_file: ground_truth.csv
  map_traversal: null
split:
  _target_: landmarks.data.split.TemporalCut
  n_eval_traversals: 1
# Optional pinhole calibration at the source resolution:
#   calibration: {camera_matrix: [[fx,0,cx],[0,fy,cy],[0,0,1]], distortion: [k1,k2,p1,p2,k3]}
# Condition labels: a `condition` column in times.csv wins; else set a rule of the time, e.g.
#   conditions: {_target_: landmarks.data.conditions.SunConditions, latitude_deg: 50.1, utc_offset_h: 1.0}
conditions: null
calibration: null
# Masks and training use at most this many training images per fold (null: all).
max_train_images: null
# Per-dataset overrides of mask-method parameters (merged into conf/method/<name>.yaml impl).
method_overrides:
  temporal:
    reference: null          # each place's first traversal; set the band to your sampling (conf/method/temporal.yaml)
