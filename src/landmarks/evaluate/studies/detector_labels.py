"""The synthetic world's detectors scored against the world's own labels, not against their mask method's masks
(stage ``detector_labels``).

For each method and seed, the infer stage's detections on the evaluation images (each fold's detector on its own
evaluation pairs' map and query images, filtered as the aligners get them: :func:`evaluation_detections`), scored
against the static instances of the rendered label images (every building, lamp post, sign pole, tree and the
skyline; at least ``landmarks.masks.quality.MIN_INSTANCE_FRACTION`` of the image and at most the infer stage's
``max_area_fraction``): COCO mAP, the share of detected area on static structure and on cars and people, one-to-one
instance recall at mask IoU 0.5, overall and per light condition (:func:`label_scores`, which is
``landmarks.detect.world_labels.scores_by_condition`` with the infer stage's own instances: a detector's row equals
its ``world_labels.json``). The row ``masks`` scores the method's own masks (score 1, the instances a training
target keeps) on up to ``max_mask_images`` of its training images the same way (:func:`mask_detections`): what a
detector that reproduced its pseudo-labels exactly would reach.

Pure functions: detections, masks and label images in, plain dicts out (:func:`markdown` renders them).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from landmarks.data.records import ImageRecord
from landmarks.data.split import spread_subset
from landmarks.detect.preprocess import downsample_masks
from landmarks.detect.world_labels import scores_by_condition
from landmarks.masks.quality import MIN_INSTANCE_FRACTION
from landmarks.types.detections import Detections

COLUMNS = ("bbox_map", "segm_map", "segm_map_50", "recall", "on_static", "on_dynamic")


@dataclass(frozen=True)
class LabelSettings:
    """conf/studies/detector_labels.yaml: the infer stage's largest detection (the instances larger than it are
    left out, as the infer stage drops such detections) and the bound on the masks row's images (None: every
    masked image). No defaults: the values are conf's."""

    max_area_fraction: float
    max_mask_images: int | None


def evaluation_detections(by_fold: Mapping[int, Mapping[str, tuple[Detections, float]]],
                          eval_ids: Mapping[int, Sequence[str]]) -> dict[str, Detections]:
    """image id -> detections of every fold's evaluation images (``load_detections``' fold index -> image id ->
    (detections, seconds); ``eval_ids``: fold index -> its evaluation image ids), in image-id order; an image in
    two folds keeps the lowest fold's."""
    out: dict[str, Detections] = {}
    for index in sorted(eval_ids):
        for image_id in eval_ids[index]:
            out.setdefault(image_id, by_fold[index][image_id][0])
    return dict(sorted(out.items()))


def mask_detections(fold_masks: Sequence[Mapping[str, np.ndarray]], records: Mapping[str, ImageRecord],
                    shape: tuple[int, int], max_images: int | None,
                    key: str = "studies.detector_labels.max_mask_images") -> dict[str, Detections]:
    """The method's own masks as detections of score 1 at ``shape`` (the evaluation size; downsampled by area as
    the detector's training targets are, the instances that vanish dropped), on at most ``max_images`` of the
    masked images, spread over places and traversals (deterministic). An image masked in two folds keeps the
    lowest fold's masks. ``key`` names the conf value in the one line a bad bound gives."""
    masks: dict[str, np.ndarray] = {}
    for fold in fold_masks:
        for image_id, m in fold.items():
            masks.setdefault(image_id, m)
    picked = sorted(spread_subset([records[i] for i in masks], max_images, key)) if masks else []
    out = {}
    for image_id in picked:
        small = downsample_masks(masks[image_id], tuple(shape))
        out[image_id] = Detections.from_masks(small[small.any(axis=(1, 2))])
    return out


def label_scores(detections: Mapping[str, Detections], labels_of: Callable[[str], np.ndarray],
                 conditions: Mapping[str, str], shape: tuple[int, int], settings: LabelSettings) -> dict:
    """``scores_by_condition`` of ``detections`` (image id -> detections at ``shape``) against the synthetic world's
    static instances of ``labels_of(image_id)``: ``{"all": ..., <condition>: ...}``, NaN (nothing detected, no
    instance) as None."""
    from landmarks.data.synthetic import is_dynamic, is_static  # the synthetic world's label encoding

    scores = scores_by_condition(dict(detections), labels_of, dict(conditions), tuple(shape), is_static, is_dynamic,
                                 MIN_INSTANCE_FRACTION, settings.max_area_fraction)
    return {c: {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
            for c, r in scores.items()}


def _f(value, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def markdown(dataset: str, results: Mapping[str, Mapping], notes: Sequence[str] = ()) -> str:
    """The study's table: per method its masks row (``results[method]["masks"]``) and a row per seed
    (``results[method]["detector"][seed]``), each over all images and each condition (:func:`label_scores`)."""
    lines = [f"# Detectors against the world's labels: {dataset}", "",
             ("The infer stage's detections on the evaluation images and each method's own masks (score 1, on its "
              "training images) against the world's static instances (`python -m stages.detector_labels`): COCO "
              "mAP, one-to-one instance recall at mask IoU 0.5, shares of detected area on static structure and on "
              "cars and people."), "",
             ("| method | landmarks | images | n | detections / image | static instances / image | box mAP "
              "| mask mAP | mask mAP@50 | instance recall@0.5 | area on static | area on dynamic |"),
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for method, r in results.items():
        rows = ([("masks", r["masks"])] if r.get("masks") else []) + [
            (f"detector, seed {seed}", by) for seed, by in r.get("detector", {}).items()]
        for what, by in rows:
            for cond, s in by.items():
                if not s.get("n_images"):
                    continue
                lines.append(f"| {method} | {what} | {cond} | {s['n_images']} | {_f(s['detections_per_image'], 2)} | "
                             f"{_f(s['instances_per_image'], 2)} | "
                             + " | ".join(_f(s.get(k), 3) for k in COLUMNS) + " |")
    lines += [""] + [f"- {n}" for n in notes] if notes else []
    return "\n".join(lines) + "\n"
