# S: the union of each image's detection masks as binary images, cross-correlated horizontally; the argmax.
name: conv
role: study
column: 2
label: S
impl:
  _target_: landmarks.align.conv.ConvAligner
  max_shift_px: 160.0
  reference_width: ${rectify.reference_width}
