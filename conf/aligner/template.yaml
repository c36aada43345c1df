# T: each query detection's masked patch searched in the map image by template matching along its row band;
# the median of the per-detection shifts. Pixel values at rectify.reference_width.
name: template
role: study
column: 1
label: T
impl:
  _target_: landmarks.align.template.TemplateAligner
  vertical_slack_px: 30.0
  max_shift_px: 160.0
  min_area_px: 20.0
  reference_width: ${rectify.reference_width}
