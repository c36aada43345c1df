# Persistent (beyond the study): landmarks from what the place's other training traversals re-find under several
# conditions (landmarks.masks.persistent; docs/persistent.md). The co-observation uses the SIFT baseline's features,
# matching rules and vote (conf/aligner/sift.yaml): on the synthetic training images its masks beat those of the
# strongest baseline's ALIKED, at a third of the time (docs/persistent.md, "Which features").
# Pixel values are at 640x320 and scale with the image.
defaults:
  - /aligner@features: sift
  - _self_
name: persistent
role: study
label: PL
impl:
  _target_: landmarks.masks.persistent.PersistentMasks
  matcher: ${..features.impl}
  feature_width: ${rectify.reference_width}   # the features as the aligners see them
  keep_top: 0.5             # the upper half, as the other methods (the ground is not a landmark)
  inlier_px: 12.0           # +-12 px at 640 wide: the aligner's 12 px voting window at 320
  min_pair_votes: 8         # a pair with fewer votes has no consensus: no evidence
  min_refound: 0.5          # re-found in half the other traversals (9 of 18 on the synthetic default)
  min_conditions: 2         # seen by day and at night (capped at the conditions a place was seen under)
  superpixel_size: 24.0
  superpixel_ruler: 10.0
  min_seeds: 1
  colour_tolerance: 20.0
  grow_steps: 3
  min_area: 600             # px at 640x320
  grabcut_iterations: 3
  grabcut_band: 10
  seed: ${seed}
