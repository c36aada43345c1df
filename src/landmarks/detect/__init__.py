"""Landmark detector: Mask R-CNN factory, weights, training loop, evaluation (mAP), inference and filters.

Modules (imported one by one; this package imports nothing, so ``detections`` stays free of torch):

- ``detections``: the ``Detections`` dataclass every aligner consumes.
- ``preprocess``: one level down the Gaussian pyramid, for images and training masks.
- ``model``: ``build_model``, a two-class torchvision Mask R-CNN (MobileNetV2-FPN or ResNet-50-FPN).
- ``weights``: the offline ImageNet MobileNetV2 file, checksums, ``load_state_dict``.
- ``train``: ``fit`` (seeded, resumable) and ``split_train_val``.
- ``infer``: ``predict``, ``filter_detections`` and ``detect``.
- ``metrics``: COCO box and mask mAP.
- ``rle``: COCO run-length encoding of masks and JSON-friendly ``Detections``.
"""
