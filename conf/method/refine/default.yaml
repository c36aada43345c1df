# The refinement chain every mask method ends with (landmarks.masks.refine.Refinement; study 3.1.1 steps 4-6):
# closing + opening, connected components, an area filter, GrabCut. Stated once; each method's file pulls it in as
# impl.refine (`- refine@impl.refine: default`) and overrides only what it changes (e.g. impl.refine.radius).
# Pixel values are at 640x320 and scale with the image (landmarks.masks.base.scale_length / scale_area).
_target_: landmarks.masks.refine.Refinement
radius: 6.4               # closing/opening element at 640x320
min_area: 1500            # px at 640x320
max_area_fraction: null
grabcut_iterations: 3
grabcut_band: 10
seed: ${seed}
