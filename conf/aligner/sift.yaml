# The SIFT baseline (whole image, no detections): the first baseline of the study, tuned by tune_sift.py:
# RootSIFT, 5 octave layers, contrast threshold 0 (the study), mutual nearest neighbours compared only within the
# 30 px vertical limit ("guided"), a 12 px voting window.
name: sift
role: baseline
label: SIFT
impl:
  _target_: landmarks.align.sift.SiftAligner
  matcher: mutual
  ratio: 0.8
  max_dy_px: 30.0
  vertical: guided
  bin_px: 1.0
  window_px: 12.0
  min_votes: 1
  reference_width: ${rectify.reference_width}
  keypoints_per_kpx: 0.0   # no keypoint budget: every keypoint of contrast threshold 0 counts (docs/sift_speed.md)
  contrast_threshold: 0.0
  edge_threshold: 10.0
  sigma: 1.6
  n_octave_layers: 5
  upsample: 1.0
  clahe_clip: 0.0
  root_sift: true
