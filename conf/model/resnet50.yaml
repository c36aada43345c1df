# Mask R-CNN with a ResNet-50-FPN backbone: the study's choice.
name: resnet50
builder:
  _target_: landmarks.detect.model.build_model
  backbone: resnet50_fpn
  num_classes: 2
  min_size: 160
  max_size: 320
# Optional local COCO Mask R-CNN weights (maskrcnn_resnet50_fpn state dict); null trains from scratch.
weights: null
