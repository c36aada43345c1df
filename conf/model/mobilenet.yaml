# Mask R-CNN with a MobileNetV2-FPN backbone: the CPU-speed choice.
name: mobilenet
builder:
  _target_: landmarks.detect.model.build_model
  backbone: mobilenet_v2_fpn
  num_classes: 2
  min_size: 160
  max_size: 320
# Optional local weights (ImageNet MobileNetV2 from `python -m stages.fetch_weights`); null trains from scratch.
weights: ${weights_file}
