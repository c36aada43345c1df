# P: Hungarian assignment (scipy linear_sum_assignment) of detection centroids by Euclidean distance, pairs with
# a vertical difference over max_dy_px forbidden; the median of the matched horizontal differences.
name: position
role: study
column: 5
label: P
impl:
  _target_: landmarks.align.position.PositionAligner
  max_dy_px: 30.0
  reference_width: ${rectify.reference_width}
