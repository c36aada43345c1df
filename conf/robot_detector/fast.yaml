# @package model.builder
# The robot's detector at frame rate (docs/robot.md, "The frame rate"): `python -m stages.teach ... +robot_detector=fast`.
# Test-time settings only, no new training: the map records the builder, and `landmarks-repeat` builds it so.
# The network sees the frame at half the evaluation size (torchvision's internal resize; boxes and masks come back
# at the frame's size), with fewer RPN proposals and detections than conf/model's.
min_size: 80
max_size: 160
rpn_pre_nms_top_n_test: 100
rpn_post_nms_top_n_test: 50
box_detections_per_img: 8
