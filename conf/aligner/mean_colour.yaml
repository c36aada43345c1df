# C: mean RGB of each detection's masked region, matched by nearest neighbour (mutual check or ratio test).
name: mean_colour
role: study
column: 6
label: C
impl:
  _target_: landmarks.align.mean_colour.MeanColourAligner
  matcher: mutual
  ratio: 0.8
  max_dy_px: 30.0
  reference_width: ${rectify.reference_width}
