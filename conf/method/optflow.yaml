# OptFlow: structure from camera motion between consecutive places of one traversal (study 3.1.2).
# The refinement is conf/method/refine/default.yaml's without the morphology (the study applies none here).
defaults:
  - refine@impl.refine: default
  - _self_
name: optflow
role: study
label: OF
impl:
  _target_: landmarks.masks.optflow.OptFlowMasks
  pyr_scale: 0.5
  levels: 6
  winsize: 20
  iterations: 5
  poly_n: 7                 # the study says 10; OpenCV documents 5 or 7 (see the module docstring)
  poly_sigma: 1.7
  quant_levels: 10
  direction_range: full
  keep_top: 0.5
  refine:
    radius: 0
