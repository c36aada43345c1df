"""Landmark detector: Mask R-CNN factory, weights, training loop, evaluation (mAP), inference and filters."""
