# SC: as S, but correlating the grayscale images restricted to the union masks (normalised).
name: conv_colour
role: study
column: 3
label: SC
impl:
  _target_: landmarks.align.conv_colour.ConvColourAligner
  max_shift_px: 160.0
  min_overlap: 0.25
  reference_width: ${rectify.reference_width}
