# Run when picked: the extra aligners use the strongest backend, ALIKED (conf/aligner/masked_aliked.yaml).
# XFeat (conf/aligner/xfeat.yaml, inherited) with keypoints only inside the detections, then
# XFeat's own matching, vertical limit and voting: the study's F (sift_masked) over the learned backend.
defaults:
  - xfeat@fine
  - _self_
name: masked_xfeat
role: manual
label: F-XF
impl:
  _target_: landmarks.align.masked_features.MaskedFeatureAligner
  fine: ${..fine.impl}
