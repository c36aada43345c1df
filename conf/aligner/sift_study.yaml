# The study's SIFT setting: contrast threshold 0, Lowe's ratio test, 30 px vertical filter after matching.
name: sift_study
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
  contrast_threshold: 0.0
  n_octave_layers: 3
  root_sift: false
