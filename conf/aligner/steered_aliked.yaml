# Beyond the study: `steered` over ALIKED (conf/aligner/aliked.yaml, inherited) instead of SIFT: ALIKED's matches all
# vote, weighted by the landmarks (landmarks.align.steered), with steered's own weights.
defaults:
  - aliked@fine
  - _self_
name: steered_aliked
role: extra
label: ST-AL
impl:
  _target_: landmarks.align.steered.SteeredAligner
  fine: ${..fine.impl}
  landmark_weight: 4.0
  background_weight: 0.5
  min_shared: 2
