# F: SIFT only inside the detection masks, then the baseline's own matching, vertical limit and voting: the
# feature, matching and voting parameters are the baseline's (conf/aligner/sift.yaml), inherited, not copied.
defaults:
  - sift
  - _self_
name: sift_masked
role: study
column: 4
label: F
impl:
  _target_: landmarks.align.sift_masked.SiftMaskedAligner
