"""Running one mask method over a rectified dataset: per fold, jobs on the training images (in parallel), their
results combined, then the masks' figures (mask quality where the images have ground-truth labels) and a gallery.

The images come from the rectified artifact (``landmarks.artifacts.rectified.Rectified``); anything with the same
``folds``, ``record_by_id``, ``image``, ``has_labels`` and ``labels`` will do.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from tqdm import tqdm

from landmarks.data.split import spread_subset
from landmarks.masks.base import MaskMethod, restrict_targets, unplanned
from landmarks.masks.quality import (
    MIN_INSTANCE_FRACTION,
    instance_counts,
    mask_quality,
    quality_ratios,
    region_instances,
)
from landmarks.masks.refine import combine_results
from landmarks.viz.gallery import label, overlay_masks, tile

GALLERY_IMAGES = 8


@dataclass
class FoldMasks:
    """One fold's masks: image id -> (N, H, W) bool for every chosen training image (none, N = 0, for an image
    the method skipped), the method's joined per-job table, seconds per target image."""

    index: int
    masks: dict[str, np.ndarray]
    table: pd.DataFrame | None
    seconds: dict[str, float]
    skipped: list[str]


@dataclass
class MethodMasks:
    """Every fold's masks, their figures (``metrics.json``) and a gallery of a few images with their masks."""

    folds: list[FoldMasks]
    metrics: dict
    gallery: np.ndarray


def _run_job(method, job, rect):
    ids = list(dict.fromkeys(job.targets + job.context))
    images = {i: rect.image(i) for i in ids}
    records = {i: rect.record_by_id[i] for i in ids}
    t0 = time.perf_counter()
    result = method.run(job, images, records)
    return result, time.perf_counter() - t0


def generate_fold(method: MaskMethod, rect, train_ids: tuple[str, ...], max_images: int | None, n_jobs: int,
                  desc: str) -> tuple[dict[str, np.ndarray], pd.DataFrame | None, dict[str, float], list[str]]:
    """Masks for up to ``max_images`` of ``train_ids`` (image id -> (N, H, W) bool), the joined tables, seconds
    per target image and the targets no job could cover. Every training image may serve as context (a partner
    visit, the next frame, a visibility series); masks are drawn on the chosen subset only."""
    records = [rect.record_by_id[i] for i in train_ids]
    chosen = set(spread_subset(records, max_images))
    jobs = restrict_targets(method.plan(records), chosen)
    skipped = unplanned([r for r in records if r.image_id in chosen], jobs)
    results, seconds = [], {}
    work = (delayed(_run_job)(method, job, rect) for job in jobs)
    for job, (result, dt) in zip(jobs, tqdm(Parallel(n_jobs=n_jobs, return_as="generator")(work), total=len(jobs),
                                            desc=desc, unit="job")):
        results.append(result)
        for t in job.targets:
            seconds[t] = seconds.get(t, 0.0) + dt / len(job.targets)
    masks, table = combine_results(results)
    return masks, table, seconds, skipped


def mask_gallery(rect, masks: dict[str, np.ndarray], method_name: str) -> np.ndarray:
    """Up to GALLERY_IMAGES images spread over the sorted ids, their masks drawn on, two per row."""
    ids = sorted(masks)
    picks = [ids[i] for i in np.linspace(0, len(ids) - 1, min(GALLERY_IMAGES, len(ids))).astype(int)] if ids else []
    cells = [label(overlay_masks(rect.image(i), masks[i]), f"{method_name} {i}: {len(masks[i])} masks") for i in picks]
    return tile([cells[k:k + 2] for k in range(0, len(cells), 2)])


def mask_metrics(rect, masks: dict[str, np.ndarray], seconds: dict[str, float], skipped: list[str]) -> dict:
    """Masks per image, seconds per image, the mask-area distribution and, where the images have ground-truth
    labels, mask precision / recall / dynamic fraction and the one-to-one instance recall at IoU 0.5, overall and per
    condition of the images (``landmarks.masks.quality``), on their upper half."""
    counts = [len(m) for m in masks.values()]
    areas = [float(inst.mean()) for m in masks.values() for inst in m]
    out = {
        "n_images": len(masks) + len(skipped),
        "n_skipped": len(skipped),
        "masks_per_image": float(np.mean(counts)) if counts else 0.0,
        "n_masks": int(sum(counts)),
        "seconds_per_image": float(np.mean(list(seconds.values()))) if seconds else 0.0,
        "area_fraction": {q: (float(np.percentile(areas, p)) if areas else None)
                          for q, p in (("p10", 10), ("median", 50), ("p90", 90), ("max", 100))},
        "area_fraction_mean": float(np.mean(areas)) if areas else None,
        "area_fraction_over_third": float(np.mean(np.asarray(areas) > 1 / 3)) if areas else None,
    }
    if rect.has_labels():
        from landmarks.data.synthetic import is_dynamic, is_static  # the synthetic world's label encoding

        total: dict[str, int] = {}
        found: dict[str, list[int]] = {}
        for image_id, m in masks.items():
            labels = rect.labels(image_id)
            region = np.zeros(labels.shape, bool)
            region[: labels.shape[0] // 2] = True  # the methods look at the upper half only
            for k, v in mask_quality(m, is_static(labels), is_dynamic(labels), region).items():
                total[k] = total.get(k, 0) + v
            counts = instance_counts(m, region_instances(labels, is_static, region, MIN_INSTANCE_FRACTION), region)
            condition = str(rect.record_by_id[image_id].condition)
            for key in ("all", condition):
                cell = found.setdefault(key, [0, 0])
                cell[0] += counts["instances_found"]
                cell[1] += counts["instances"]
        out.update({k: (None if np.isnan(v) else v) for k, v in quality_ratios(total).items()})
        out["instance_recall"] = found["all"][0] / found["all"][1] if found.get("all", [0, 0])[1] else None
        out["instance_recall_by_condition"] = {c: (f / n if n else None) for c, (f, n) in sorted(found.items())
                                               if c != "all"}
    return out


def generate_masks(method: MaskMethod, rect, method_name: str, max_images: int | None = None,
                   n_jobs: int = 1) -> MethodMasks:
    """``method``'s masks on every fold's training images (at most ``max_images`` per fold), their figures over
    all folds (an image in several folds counts once, with its last fold's masks) and the gallery."""
    folds: list[FoldMasks] = []
    all_masks, all_seconds, all_skipped = {}, {}, []
    for fold in rect.folds:
        masks, table, seconds, skipped = generate_fold(method, rect, fold.train_ids, max_images, n_jobs,
                                                       f"{method_name} fold {fold.index}")
        for image_id in skipped:
            masks.setdefault(image_id, np.zeros((0, *rect.image(image_id).shape[:2]), bool))
        folds.append(FoldMasks(fold.index, masks, table, seconds, skipped))
        all_masks.update(masks)
        all_seconds.update(seconds)
        all_skipped += skipped
    skipped_ids = set(all_skipped)
    metrics = mask_metrics(rect, {k: v for k, v in all_masks.items() if k not in skipped_ids}, all_seconds, all_skipped)
    return MethodMasks(folds, metrics, mask_gallery(rect, all_masks, method_name))
