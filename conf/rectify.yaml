# @package rectify
# Working resolution for mask generation (the study: 640 wide); the height keeps the source aspect ratio.
width: 640
height: null
# Gaussian-pyramid levels from the working to the evaluation resolution (1: 640 -> 320, as the study).
pyramid_levels: 1
# Pixel thresholds in the project are stated at this evaluation width and scaled to the actual one.
reference_width: 320
