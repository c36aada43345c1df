# Beyond the study: ALIKED (conf/aligner/aliked.yaml, inherited) with keypoints only inside the detections, then
# ALIKED's own matching, vertical limit and voting: the study's F (sift_masked) over the learned backend.
defaults:
  - aliked@fine
  - _self_
name: masked_aliked
role: extra
label: F-AL
impl:
  _target_: landmarks.align.masked_features.MaskedFeatureAligner
  fine: ${..fine.impl}
