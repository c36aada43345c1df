# Run when picked: the extra aligners use the strongest backend, ALIKED (conf/aligner/steered_aliked.yaml).
# `steered` over XFeat (conf/aligner/xfeat.yaml, inherited) instead of SIFT: XFeat's matches all
# vote, weighted by the landmarks (landmarks.align.steered), with steered's own weights.
defaults:
  - xfeat@fine
  - _self_
name: steered_xfeat
role: manual
label: ST-XF
impl:
  _target_: landmarks.align.steered.SteeredAligner
  fine: ${..fine.impl}
  landmark_weight: 4.0
  background_weight: 0.5
  min_shared: 2
