# @package studies.detector_labels
# The synthetic world's detectors (the infer stage's detections) and each method's own masks against the world's
# static instances: COCO mAP, instance recall at mask IoU 0.5, shares of area on static structure and on cars and
# people, per light condition (`python -m stages.detector_labels`; landmarks.evaluate.studies.detector_labels).
# Writes <results>/<dataset>/studies/<name>.{json,md}. The smallest instance counted is the infer stage's own
# (landmarks.masks.quality.MIN_INSTANCE_FRACTION), so that a detector's row equals its world_labels.json.
name: detector_labels
# Instances larger than the infer stage's largest detection are left out (it drops such detections).
max_area_fraction: ${infer.max_area_fraction}
# The masks row: at most this many of a method's masked images, spread over places and traversals (null: all; the
# synthetic default masks 160).
max_mask_images: 200
