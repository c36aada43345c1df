# Autodidact: structure from appearance change between two visits of a place, 32 colours (study 3.1.1).
# Pixel values are at 640x320 and scale with the image (landmarks.masks.base.scale_length / scale_area).
# The refinement (radius 6.4, min_area 1500, GrabCut) is conf/method/refine/default.yaml's, unchanged.
defaults:
  - refine@impl.refine: default
  - _self_
name: autodidact32
role: study
label: A32
impl:
  _target_: landmarks.masks.autodidact.AutodidactMasks
  colours: 32
  partners: 2               # each training image is paired with its 2 nearest-in-time other traversals
  pairing: nearest
  keep_top: 0.5             # cut the lower half (ground) away
  clip_percent: 1.0         # clip the top 1 % of accumulator values
  blur_sigma: 1.0
  min_threshold: 50
  max_threshold: 250        # the study's blob-detector setting
  threshold_step: 10
  min_repeatability: 2
  # OpenCV's default 10 fuses neighbouring peaks of a 32x32 (or 64x64) accumulator into one blob between them (a
  # test in tests/test_masks_autodidact.py shows it); 3 keeps them apart.
  min_dist_between_blobs: 3
  min_inertia_ratio: 0.05   # filter by inertia only, as the study
  blob_color: 255
  dedup_iou: 0.8
  seed: ${seed}
