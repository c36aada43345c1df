# No mask method: the SIFT baseline aligns whole images without detections.
name: none
role: baseline
label: none
impl: null
