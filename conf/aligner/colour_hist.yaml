# CH: as C with a 50-bin grayscale histogram of each masked region.
name: colour_hist
role: study
column: 7
label: CH
impl:
  _target_: landmarks.align.colour_hist.ColourHistAligner
  bins: 50
  distance: l2
  matcher: mutual
  ratio: 0.8
  max_dy_px: 30.0
  reference_width: ${rectify.reference_width}
