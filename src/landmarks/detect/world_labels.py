"""Detections scored against a world's ground-truth labels rather than against the method's own pseudo-labels.

A detector learns to reproduce its mask method's masks; its validation mAP says how well it does that, not whether
what it finds are landmarks. Where the world knows its objects (the synthetic world's label images: every
building, lamp post, sign pole, tree and the skyline its own static instance, cars and people dynamic), the
static instances are the landmarks a perfect method would find. :func:`static_instances` makes them instance
masks; :func:`score_against_labels` gives, over a set of images, the COCO mAP of the detections against them
(``landmarks.detect.metrics``, the training's own evaluation code), the share of detected area on static
structure and on dynamic objects, and the one-to-one instance recall at a mask IoU threshold.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import cv2
import numpy as np

from landmarks.detect.metrics import mean_average_precision
from landmarks.detect.preprocess import downsample_masks
from landmarks.masks.quality import matched_instances
from landmarks.types.detections import Detections


def labels_at(labels: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """A label image resampled to ``shape`` = (h, w) by nearest neighbour (label values are ids, not intensities)."""
    labels = np.asarray(labels)
    if labels.shape == tuple(shape):
        return labels
    h, w = shape
    return cv2.resize(labels.astype(np.int32), (w, h), interpolation=cv2.INTER_NEAREST)


def static_instances(labels: np.ndarray, is_static: Callable[[np.ndarray], np.ndarray], shape: tuple[int, int],
                     min_area_fraction: float = 0.001, max_area_fraction: float = 1.0) -> np.ndarray:
    """The static structure instances of a label image as (N, h, w) bool masks at ``shape`` = (h, w).

    labels: (H, W) int label image; ``is_static(labels)`` marks the static pixels (each label value is one
    instance). The masks are downsampled to ``shape`` by area, as the detector's training targets are. Instances
    covering less than ``min_area_fraction`` of the image at ``shape`` (too small to detect) or more than
    ``max_area_fraction`` (the infer stage drops detections that large) are left out. Ordered by label value.
    """
    labels = np.asarray(labels)
    ids = np.unique(labels[is_static(labels)])
    full = labels[None] == ids[:, None, None] if len(ids) else np.zeros((0, *labels.shape), bool)
    small = downsample_masks(full, tuple(shape)) if full.shape[1:] != tuple(shape) else full
    area = small.reshape(len(small), -1).mean(axis=1) if len(small) else np.zeros(0)
    return small[(area >= min_area_fraction) & (area <= max_area_fraction)]


def _area_counts(det: Detections, static: np.ndarray, dynamic: np.ndarray) -> np.ndarray:
    union = det.masks.any(axis=0) if len(det) else np.zeros(static.shape, bool)
    return np.array([union.sum(), (union & static).sum(), (union & dynamic).sum()], np.int64)


def score_against_labels(detections: Sequence[Detections], truths: Sequence[np.ndarray],
                         statics: Sequence[np.ndarray], dynamics: Sequence[np.ndarray],
                         iou: float = 0.5) -> dict:
    """How well ``detections`` find the world's static instances, over a set of images (one of each per image).

    truths: (N, H, W) bool static instances per image (:func:`static_instances`); statics, dynamics: (H, W) bool
    static-structure and dynamic-object pixels at the detections' size. Returns the COCO metrics
    (``bbox_map``, ``bbox_map_50``, ``segm_map``, ``segm_map_50``), ``on_static`` and ``on_dynamic`` (shares of the
    union of detected area), ``recall`` (instances matched one-to-one at mask IoU >= ``iou``, over all
    instances), and ``n_images``, ``detections_per_image``, ``instances_per_image``.
    """
    if not len(detections) == len(truths) == len(statics) == len(dynamics):
        raise ValueError(f"{len(detections)} detections, {len(truths)} truths, {len(statics)} static and "
                         f"{len(dynamics)} dynamic maps")
    if not len(detections):
        return {"n_images": 0}
    counts = np.zeros(3, np.int64)
    matched = 0
    for det, truth, static, dynamic in zip(detections, truths, statics, dynamics):
        counts += _area_counts(det, static, dynamic)
        matched += matched_instances(det.masks, truth, iou)
    n_truth = int(sum(len(t) for t in truths))
    return {
        **mean_average_precision(list(detections), list(truths)),
        "on_static": float(counts[1] / counts[0]) if counts[0] else float("nan"),
        "on_dynamic": float(counts[2] / counts[0]) if counts[0] else float("nan"),
        "recall": matched / n_truth if n_truth else float("nan"),
        "n_images": len(detections),
        "detections_per_image": float(np.mean([len(d) for d in detections])),
        "instances_per_image": n_truth / len(detections),
    }


def scores_by_condition(detections: dict[str, Detections], labels_of: Callable[[str], np.ndarray],
                        conditions: dict[str, str], shape: tuple[int, int], is_static: Callable[[np.ndarray], np.ndarray],
                        is_dynamic: Callable[[np.ndarray], np.ndarray], min_area_fraction: float,
                        max_area_fraction: float) -> dict:
    """:func:`score_against_labels` of ``detections`` (image id -> detections at ``shape``) over all their images
    (``"all"``) and over the images of each condition (``conditions``: image id -> label; an unlabelled image counts
    under ``"all"`` only). The truths are :func:`static_instances` of ``labels_of(image_id)``."""
    ids = sorted(detections)
    truths, statics, dynamics = [], [], []
    for image_id in ids:
        labels = labels_of(image_id)
        small = labels_at(labels, shape)
        truths.append(static_instances(labels, is_static, shape, min_area_fraction, max_area_fraction))
        statics.append(is_static(small))
        dynamics.append(is_dynamic(small))

    def on(idx: list[int]) -> dict:
        return score_against_labels([detections[ids[i]] for i in idx], [truths[i] for i in idx],
                                    [statics[i] for i in idx], [dynamics[i] for i in idx])

    out = {"all": on(list(range(len(ids))))}
    for condition in sorted({conditions[i] for i in ids if i in conditions}):
        out[condition] = on([k for k, i in enumerate(ids) if conditions.get(i) == condition])
    return out
