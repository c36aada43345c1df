"""COCO-style mean average precision of landmark detections, for boxes and masks.

torchmetrics' ``MeanAveragePrecision`` with the pycocotools backend computes exactly COCO's numbers: ``map`` is
AP averaged over IoU thresholds 0.50:0.05:0.95 (up to 100 detections per image), ``map_50`` is AP at IoU 0.5.
Ground-truth boxes are the bounding boxes of the ground-truth masks. With no ground truth at all the metrics
are undefined and, by COCO's convention, -1.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torchmetrics.detection import MeanAveragePrecision

from landmarks.detect.settings import METRIC_NAMES
from landmarks.types.detections import Detections


def _as_target(target: Detections | np.ndarray) -> Detections:
    return target if isinstance(target, Detections) else Detections.from_masks(target)


def _to_torch(det: Detections, with_scores: bool) -> dict[str, torch.Tensor]:
    out = {
        "boxes": torch.from_numpy(det.boxes),
        "labels": torch.ones(len(det), dtype=torch.int64),  # one class: landmark
        "masks": torch.from_numpy(det.masks),
    }
    if with_scores:
        out["scores"] = torch.from_numpy(det.scores)
    return out


def mean_average_precision(
    predictions: Sequence[Detections], targets: Sequence[Detections | np.ndarray]
) -> dict[str, float]:
    """COCO mAP of ``predictions`` against ``targets``, one of each per image.

    predictions: ``Detections`` with scores; keep low-scoring detections in them (AP ranks by score, and
        cutting at a threshold only lowers recall).
    targets: ground truth per image, as (N, H, W) bool instance masks or ``Detections`` (scores unused).
    Returns ``{"bbox_map", "bbox_map_50", "segm_map", "segm_map_50"}`` as floats.
    """
    if len(predictions) != len(targets):
        raise ValueError(f"{len(predictions)} predictions for {len(targets)} targets")
    metric = MeanAveragePrecision(iou_type=("bbox", "segm"), backend="pycocotools")
    for pred, target in zip(predictions, targets):
        target = _as_target(target)
        if pred.image_shape != target.image_shape:
            raise ValueError(f"predictions of shape {pred.image_shape} for a target of shape {target.image_shape}")
        metric.update([_to_torch(pred, True)], [_to_torch(target, False)])
    result = metric.compute()
    return {name: float(result[name]) for name in METRIC_NAMES}


def mean_average_precision_by(
    predictions: Sequence[Detections], targets: Sequence[Detections | np.ndarray], labels: Sequence[str]
) -> dict[str, dict]:
    """``mean_average_precision`` of each label's images (e.g. the light condition or season of each image).

    labels: one per image. Returns ``{label: {**metrics, "n_val": images with that label}}`` in order of first
    appearance; a label no image carries is absent.
    """
    if not len(predictions) == len(targets) == len(labels):
        raise ValueError(f"{len(predictions)} predictions, {len(targets)} targets and {len(labels)} labels")
    out = {}
    for label in dict.fromkeys(str(x) for x in labels):
        idx = [i for i, x in enumerate(labels) if str(x) == label]
        out[label] = {**mean_average_precision([predictions[i] for i in idx], [targets[i] for i in idx]),
                      "n_val": len(idx)}
    return out
