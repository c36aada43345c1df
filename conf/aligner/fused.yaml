# Beyond the study: a landmark aligner gives a coarse shift and a window; the baseline's SIFT matches voting inside
# that window refine it. The coarse aligner and the SIFT settings are those groups' own files, composed here:
# pick another coarse aligner by editing the `template@coarse` line below.
defaults:
  - template@coarse
  - sift@fine
  - _self_
name: fused
role: extra
label: FU
impl:
  _target_: landmarks.align.fused.FusedAligner
  coarse: ${..coarse.impl}
  fine: ${..fine.impl}
  window_px: 20.0
  min_votes: 3
  reference_width: ${rectify.reference_width}
