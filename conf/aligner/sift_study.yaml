# The study's SIFT setting: contrast threshold 0 and otherwise OpenCV's SIFT, Lowe's ratio test, the 30 px vertical
# limit as a filter after matching, a 5 px voting window. Its one home (SiftAligner has no defaults).
name: sift_study
role: manual   # run only when picked: +aligner=sift_study (not `off`: YAML reads that as false)
label: SIFT-study
impl:
  _target_: landmarks.align.sift.SiftAligner
  matcher: ratio
  ratio: 0.8
  max_dy_px: 30.0
  vertical: filter
  bin_px: 1.0
  window_px: 5.0
  min_votes: 1
  reference_width: ${rectify.reference_width}
  keypoints_per_kpx: 0.0   # no keypoint budget
  contrast_threshold: 0.0
  edge_threshold: 10.0     # OpenCV's default
  sigma: 1.6               # OpenCV's default
  n_octave_layers: 3       # OpenCV's default
  upsample: 1.0
  clahe_clip: 0.0
  root_sift: false
