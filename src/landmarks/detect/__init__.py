"""Landmark detector: Mask R-CNN factory, weights, training loop, evaluation (mAP), inference and filters.

Modules (imported one by one; this package imports nothing). ``Detections`` and its RLE form live in
``landmarks.types``, below every room.

- ``preprocess``: training pairs down the Gaussian pyramid to the evaluation resolution (``pyramid_levels``).
- ``model``: ``build_model``, a two-class torchvision Mask R-CNN (MobileNetV2-FPN or ResNet-50-FPN).
- ``weights``: the offline ImageNet MobileNetV2 file, checksums, ``load_state_dict``.
- ``train``: ``fit`` (seeded, resumable) and ``split_train_val``.
- ``settings``: the training settings' ranges (``TRAINING_RULES``), which ``fit`` and the stages check.
- ``infer``: ``predict``, ``filter_detections`` and ``detect``.
- ``metrics``: COCO box and mask mAP.
- ``detector``: ``DetectorSpec``, ``build_detector`` (seeded, pretrained weights) and ``load_detector`` (trained).
- ``checkpoint``: per-epoch training checkpoints named by ``training_key``; damaged ones ignored.
- ``train_folds``: ``train_method``, every fold's detector of a mask method (the train stage's work).
- ``infer_folds``: ``detect_method``, every fold's detections of a mask method and the gallery (the infer stage's).
"""
