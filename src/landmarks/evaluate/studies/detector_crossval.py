"""Detector quality on a validation set large enough to mean something: each fold's detector against the masks of the
images it never trained on (the other folds' masked images), pooled over the folds (stage ``detector_crossval``).

The training stage validates each fold on the 10 % of its own masked images it held out: on a small real set that is
2-6 images, whose mAP means little. Masks (the method's own pseudo-labels) exist on every fold's training images,
and on a set with folds over places or traversals most of them are images another fold never saw. For fold ``f``
the held-out images are those masked in any other fold but not in ``f`` (:func:`held_out_masks`; an image in
several other folds keeps the masks of the lowest), at most ``max_images_per_fold`` of them spread over places and
traversals (:func:`spread_held_out`, deterministic). The fold's detector runs on them as the infer stage runs it
(``landmarks.detect.infer.predict`` with ``min_score``: the detections it keeps by score, before its area filter),
and the predictions of every fold are pooled into one COCO mAP over all of them (``landmarks.detect.metrics``, the
training's own evaluation code), overall and per condition label of the images (:func:`crossval_scores`). Beside
it, the training's own validation mAP (``metrics.json``, mean over folds: :func:`own_validation`).

A dataset of one fold (the synthetic world's temporal cut) has no held-out images: its rows say so.
Pure functions: masks, images, models and detections in, plain dicts out (:func:`markdown` renders them).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from landmarks.data.records import ImageRecord
from landmarks.data.split import spread_subset
from landmarks.types.detections import Detections

SHOWN = ("bbox_map", "segm_map", "segm_map_50")  # the own validation's columns


@dataclass(frozen=True)
class CrossvalSettings:
    """conf/studies/detector_crossval.yaml: the infer stage's score filter, mask threshold and precision, and the
    bound on the held-out images per fold (None: all). No defaults: the values are conf's."""

    min_score: float
    mask_threshold: float
    precision: str
    max_images_per_fold: int | None


def held_out_masks(fold_masks: Sequence[Mapping[str, np.ndarray]]) -> list[dict[str, np.ndarray]]:
    """Per fold, {image id: masks} of the images masked in another fold but not in this one (lowest other fold)."""
    out = []
    for f, own in enumerate(fold_masks):
        other: dict[str, np.ndarray] = {}
        for g, masks in enumerate(fold_masks):
            if g != f:
                for image_id, m in masks.items():
                    if image_id not in own:
                        other.setdefault(image_id, m)
        out.append(other)
    return out


def spread_held_out(held: Mapping[str, np.ndarray], records: Mapping[str, ImageRecord], max_images: int | None,
                    key: str = "studies.detector_crossval.max_images_per_fold") -> dict[str, np.ndarray]:
    """At most ``max_images`` of ``held`` (image id -> masks), spread over places and traversals as the masks' own
    training subset is (``landmarks.data.split.spread_subset``), in image-id order. ``key`` names the conf value in
    the one line a bad bound gives."""
    picked = spread_subset([records[i] for i in held], max_images, key) if held else []
    return {i: held[i] for i in sorted(picked)}


def predict_held_out(model, images: Iterable[np.ndarray], settings: CrossvalSettings,
                     progress: Callable[[], None] | None = None) -> list[Detections]:
    """The detections ``model`` gives each image (evaluation resolution), as the infer stage runs it: those scoring
    at least ``min_score``, before the area filter. One image at a time, ``progress()`` after each."""
    from landmarks.detect.infer import predict  # torch: only where a detector runs

    out = []
    for image in images:
        out += predict(model, [image], mask_threshold=settings.mask_threshold, min_score=settings.min_score,
                       precision=settings.precision)
        if progress is not None:
            progress()
    return out


def crossval_scores(predictions: Sequence[Detections], targets: Sequence[np.ndarray], ids: Sequence[str],
                    conditions: Mapping[str, str]) -> dict:
    """The pooled scores of ``predictions`` against ``targets`` ((N, H, W) bool masks), one of each per image
    ``ids``: ``n_images``, ``detections_per_image``, ``masks_per_image``, ``all`` (the COCO metrics) and
    ``by_condition`` ({label: metrics and ``n_images``} over the labelled images, labels sorted). Undefined
    figures (no image) are None."""
    from landmarks.detect.metrics import mean_average_precision, mean_average_precision_by

    if not len(predictions) == len(targets) == len(ids):
        raise ValueError(f"{len(predictions)} predictions, {len(targets)} targets and {len(ids)} image ids")
    labelled = [k for k, image_id in enumerate(ids) if image_id in conditions]
    by = mean_average_precision_by([predictions[k] for k in labelled], [targets[k] for k in labelled],
                                   [conditions[ids[k]] for k in labelled]) if labelled else {}
    return plain({
        "n_images": len(ids),
        "detections_per_image": float(np.mean([len(p) for p in predictions])) if len(ids) else None,
        "masks_per_image": float(np.mean([len(t) for t in targets])) if len(ids) else None,
        "all": mean_average_precision(list(predictions), list(targets)) if len(ids) else None,
        "by_condition": {c: {**{k: v for k, v in r.items() if k != "n_val"}, "n_images": r["n_val"]}
                         for c, r in sorted(by.items())},
    })


def own_validation(trained: Mapping[str, Mapping]) -> dict:
    """The training's own validation (a models folder's ``metrics.json``: fold stem -> its metrics): the mean over
    folds of ``final``'s :data:`SHOWN` metrics and the number of validation images over the folds."""
    return plain({"metrics": {k: float(np.mean([m["final"][k] for m in trained.values()])) for k in SHOWN},
                  "n_images": int(sum(int(m.get("n_val", 0)) for m in trained.values()))})


def plain(value):
    """``value`` with every NaN float as None (JSON has no NaN), nested dicts and lists included."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def _f(value, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def markdown(dataset: str, results: Mapping[str, Mapping[str, dict]], n_folds: int,
             notes: Sequence[str] = ()) -> str:
    """The study's table (one row per method and seed: ``results[method][seed]`` as :func:`crossval_row` gives),
    with what was left out (``notes``) below it."""
    lines = [f"# Detectors on the images their fold never trained on: {dataset}", "",
             ("Each fold's detector against its method's masks on the images masked in another fold only (pooled over "
              f"the {n_folds} fold{'s' if n_folds != 1 else ''}; `python -m stages.detector_crossval`). Detections: "
              "those the infer stage keeps by score, before its area filter. Own validation: the training's held-out "
              "share of its own masked images (mean over folds)."), "",
             ("| method | seed | held-out images | detections / image | masks / image | box mAP | mask mAP "
              "| mask mAP@50 | per condition: mask mAP (images) | own validation: images, mask mAP |"),
             "|---|---:|---:|---:|---:|---:|---:|---:|---|---|"]
    for method, seeds in results.items():
        for seed, r in seeds.items():
            a = r["all"] or {}
            conds = ", ".join(f"{c} {_f(v['segm_map'], 3)} ({v['n_images']})" for c, v in r["by_condition"].items())
            own = r["own_validation"]
            lines.append(f"| {method} | {seed} | {r['n_images']} | {_f(r['detections_per_image'], 2)} | "
                         f"{_f(r['masks_per_image'], 2)} | {_f(a.get('bbox_map'), 3)} | {_f(a.get('segm_map'), 3)} | "
                         f"{_f(a.get('segm_map_50'), 3)} | {conds or '-'} | {own['n_images']}, "
                         f"{_f(own['metrics']['segm_map'], 3)} |")
    if not any(r["n_images"] for seeds in results.values() for r in seeds.values()):
        lines += ["", "No held-out images: " + ("one fold, so every masked image is its own fold's."
                                                if n_folds == 1 else "no image is masked in another fold only.")]
    lines += [""] + [f"- {n}" for n in notes] if notes else []
    return "\n".join(lines) + "\n"


def crossval_row(fold_masks: Sequence[Mapping[str, np.ndarray]], fold_indices: Sequence[int],
                 records: Mapping[str, ImageRecord], conditions: Mapping[str, str], trained: Mapping[str, Mapping],
                 settings: CrossvalSettings, samples: Callable[[dict], list[tuple[np.ndarray, np.ndarray]]],
                 model_of: Callable[[int], object], progress: Callable[[int], Callable[[], None]] | None = None
                 ) -> dict:
    """One method and seed: every fold's detector on its held-out images, pooled.

    fold_masks: per fold (in ``fold_indices`` order), image id -> (N, H, W) masks at the working resolution (the
    mask files). samples(masks) -> [(image, masks)] at the evaluation resolution in image-id order (the training's
    own ``training_samples``); model_of(fold index) -> that fold's trained detector, asked only for a fold with
    held-out images; progress(n) -> a callback called after each of the fold's n images. Returns
    :func:`crossval_scores` plus ``per_fold`` (fold index -> held-out images), ``own_validation`` and
    ``held_out_available`` (fold index -> images before the bound).
    """
    held_all = held_out_masks(fold_masks)
    predictions, targets, ids, per_fold, available = [], [], [], {}, {}
    for index, held in zip(fold_indices, held_all):
        picked = spread_held_out(held, records, settings.max_images_per_fold)
        per_fold[str(index)], available[str(index)] = len(picked), len(held)
        if not picked:
            continue
        pairs = samples(picked)
        step = progress(len(pairs)) if progress is not None else None
        predictions += predict_held_out(model_of(index), [image for image, _ in pairs], settings, step)
        targets += [m for _, m in pairs]
        ids += sorted(picked)
    return {**crossval_scores(predictions, targets, ids, conditions), "per_fold": per_fold,
            "held_out_available": available, "own_validation": own_validation(trained)}
