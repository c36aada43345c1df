# Beyond the study: the baseline's SIFT matches all vote, weighted by the landmarks (landmarks.align.steered): a
# match between corresponding detections (instances paired by the matches they share) votes landmark_weight, a match
# outside every detection background_weight, any other 1. Beside `fused`, which trusts a coarse window instead.
defaults:
  - sift@fine
  - _self_
name: steered
role: extra
label: ST
impl:
  _target_: landmarks.align.steered.SteeredAligner
  fine: ${..fine.impl}
  landmark_weight: 4.0
  background_weight: 0.5
  min_shared: 2
