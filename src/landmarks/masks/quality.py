"""Mask quality against ground-truth object labels (the synthetic world knows which pixels are static structure).

For the masks of one image: precision = fraction of mask area on static structures; recall = fraction of the
static-structure area (in the region the method looks at) covered; dynamic = fraction of mask area on dynamic
objects, which a good landmark method avoids. Areas are of the union of an image's instance masks. Instance recall:
the share of the world's static instances (each static label value one instance) that a one-to-one assignment
(maximal total IoU, ``scipy.optimize.linear_sum_assignment``) pairs with a mask of IoU at least 0.5.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.optimize import linear_sum_assignment

# A static instance smaller than this share of the image is too small to count as missed (the masks' instance recall
# here, the detections' in landmarks.detect.infer_folds and in the detector_labels study,
# landmarks.evaluate.studies.detector_labels).
MIN_INSTANCE_FRACTION = 0.001


def mask_quality(masks: np.ndarray, static: np.ndarray, dynamic: np.ndarray, region: np.ndarray | None = None) -> dict:
    """Pixel counts for one image; sum them over images, then call :func:`quality_ratios`.

    masks: (N, H, W) bool. static/dynamic: (H, W) bool ground truth. region: (H, W) bool where recall is
    counted (default everywhere).
    """
    union = np.asarray(masks, bool).any(axis=0) if len(masks) else np.zeros(static.shape, bool)
    region = np.ones(static.shape, bool) if region is None else region
    return {
        "mask_px": int(union.sum()),
        "on_static_px": int((union & static).sum()),
        "on_dynamic_px": int((union & dynamic).sum()),
        "static_px": int((static & region).sum()),
        "static_covered_px": int((union & static & region).sum()),
    }


def quality_ratios(counts: dict) -> dict:
    """precision, recall and dynamic fraction from summed :func:`mask_quality` counts (NaN where undefined)."""

    def ratio(a, b):
        return float(counts[a]) / counts[b] if counts[b] else float("nan")

    return {
        "precision": ratio("on_static_px", "mask_px"),
        "recall": ratio("static_covered_px", "static_px"),
        "dynamic_fraction": ratio("on_dynamic_px", "mask_px"),
    }


def mask_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(len(a), len(b)) IoU of two stacks of bool masks of one size."""
    fa = np.asarray(a, bool).reshape(len(a), -1).astype(np.float32)
    fb = np.asarray(b, bool).reshape(len(b), -1).astype(np.float32)
    inter = fa @ fb.T
    union = fa.sum(1)[:, None] + fb.sum(1)[None, :] - inter
    return np.divide(inter, union, out=np.zeros_like(inter), where=union > 0)


def matched_instances(detected: np.ndarray, truth: np.ndarray, iou: float = 0.5) -> int:
    """How many ground-truth instances a one-to-one assignment (maximal total IoU) pairs with a detection of mask
    IoU >= ``iou``."""
    if not len(detected) or not len(truth):
        return 0
    overlap = mask_iou(detected, truth)
    rows, cols = linear_sum_assignment(overlap, maximize=True)
    return int((overlap[rows, cols] >= iou).sum())


def region_instances(labels: np.ndarray, is_static: Callable[[np.ndarray], np.ndarray], region: np.ndarray,
                     min_area_fraction: float) -> np.ndarray:
    """(N, H, W) bool: the static instances of a label image cut to ``region``, those covering at least
    ``min_area_fraction`` of the image there (smaller ones are too small to find), ordered by label value."""
    labels = np.asarray(labels)
    ids = np.unique(labels[is_static(labels) & region])
    inst = (labels[None] == ids[:, None, None]) & region[None] if len(ids) else np.zeros((0, *labels.shape), bool)
    return inst[inst.reshape(len(inst), -1).mean(axis=1) >= min_area_fraction] if len(inst) else inst


def instance_counts(masks: np.ndarray, truth: np.ndarray, region: np.ndarray, iou: float = 0.5) -> dict:
    """``instances`` and ``instances_found`` (matched one-to-one at IoU >= ``iou``, masks cut to ``region``) for one
    image; sum them over images."""
    cut = np.asarray(masks, bool) & region[None] if len(masks) else np.asarray(masks, bool)
    return {"instances": int(len(truth)), "instances_found": matched_instances(cut, truth, iou)}
