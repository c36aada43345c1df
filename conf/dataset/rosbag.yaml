# A robot's own ROS bags, one per traversal (recipe in README.md):
#   python -m stages.rectify dataset=rosbag dataset.loader.root=/data/bags dataset.loader.image_topic=/camera/image_raw
# The results folder's name: the bag folder's name unless given (dataset.name=...), so that two recordings never
# share (and silently replace) one results folder.
name: ${root_name:${dataset.loader.root}}
loader:
  _target_: landmarks.data.rosbag.load_rosbag
  root: ???                    # a folder of *.bag files (ROS 1) and/or ROS 2 bag folders: one per traversal
  name: ${dataset.name}
  image_topic: /camera/image_raw           # sensor_msgs/Image or sensor_msgs/CompressedImage
  odometry_topic: /odom                    # nav_msgs/Odometry: the travelled distance that places are sampled by
  camera_info_topic: null                  # sensor_msgs/CameraInfo: undistorts the images (plumb_bob, rational_polynomial)
  place_spacing_m: 1.0                     # one place per metre of odometry, as the study
  ground_truth_file: ground_truth.csv      # optional: traversal,place,shift_px (place in metres); without it: aligned, not scored
  map_traversal: null                      # a bag's name; null: the earliest traversal
  min_step_m: 0.01                         # odometry distance grows once the pose moved this far (noise at a stop is not distance)
split:
  _target_: landmarks.data.split.TemporalCut
  n_eval_traversals: 1
# Condition labels: e.g. conditions: {_target_: landmarks.data.conditions.SunConditions, latitude_deg: 50.1}
conditions: null
calibration: null              # the CameraInfo topic gives the calibration, per bag
# Masks and training use at most this many training images per fold (null: all).
max_train_images: null
# Per-dataset overrides of mask-method parameters (merged into conf/method/<name>.yaml impl).
method_overrides:
  temporal:
    reference: null          # each place's first traversal; set the band to your sampling (conf/method/temporal.yaml)
