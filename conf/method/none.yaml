# No mask method: the SIFT baseline aligns whole images without detections.
name: none
label: none
impl: null
