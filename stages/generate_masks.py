"""Stage `generate_masks`: discover landmark masks on each fold's training images with one unsupervised method.

``python -m stages.generate_masks +method=autodidact32`` (or every method of the pipeline without ``+method``).
Writes ``<results>/<dataset>/masks/<method>/``: ``fold<k>.json`` (COCO instance masks, RLE, working resolution),
``tables/fold<k>.csv`` (a method's per-job table, e.g. Temporal's FreMEn parameters), ``metrics.json`` (masks
per image, seconds per image, mask-area distribution and, where the dataset has ground-truth labels, mask
precision / recall / dynamic fraction) and ``gallery.png``.
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd
from hydra.utils import instantiate
from joblib import Parallel, delayed
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from landmarks.artifacts import Layout
from landmarks.artifacts.atomic import (
    atomic_dir,
    write_bytes_atomic,
    write_csv_atomic,
    write_json_atomic,
)
from landmarks.artifacts.rectified import IMAGES_DIR, PROVENANCE_JSON, Rectified
from landmarks.data.imageio import encode_png
from landmarks.data.split import spread_subset
from landmarks.evaluate.gallery import label, overlay_masks, tile
from landmarks.masks.base import restrict_targets, unplanned
from landmarks.masks.coco import to_coco
from landmarks.masks.quality import mask_quality, quality_ratios
from landmarks.masks.refine import combine_results
from stages.cli import StageError, component, layout_of, selected_methods, stage_main

GALLERY_IMAGES = 8


def method_config(cfg: DictConfig, name: str) -> DictConfig:
    """The method's config with the dataset's overrides for it (``dataset.method_overrides.<name>``) merged in."""
    method = component(cfg, "method", name)
    overrides = cfg.dataset.get("method_overrides", {}) or {}
    if name in overrides:
        method = OmegaConf.merge(method, {"impl": overrides[name]})
    return method


def _run_job(method, job, rect: Rectified):
    ids = list(dict.fromkeys(job.targets + job.context))
    images = {i: rect.image(i) for i in ids}
    records = {i: rect.record_by_id[i] for i in ids}
    t0 = time.perf_counter()
    result = method.run(job, images, records)
    return result, time.perf_counter() - t0


def generate(method, rect: Rectified, train_ids: tuple[str, ...], max_images: int | None, n_jobs: int, desc: str):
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


def _gallery(rect: Rectified, masks: dict[str, np.ndarray], method_name: str) -> np.ndarray:
    ids = sorted(masks)
    picks = [ids[i] for i in np.linspace(0, len(ids) - 1, min(GALLERY_IMAGES, len(ids))).astype(int)] if ids else []
    cells = [label(overlay_masks(rect.image(i), masks[i]), f"{method_name} {i}: {len(masks[i])} masks") for i in picks]
    return tile([cells[k:k + 2] for k in range(0, len(cells), 2)])


def _metrics(rect: Rectified, masks: dict, seconds: dict, skipped: list) -> dict:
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
        from landmarks.data.synthetic import is_dynamic, is_static

        total: dict[str, int] = {}
        for image_id, m in masks.items():
            labels = rect.labels(image_id)
            region = np.zeros(labels.shape, bool)
            region[: labels.shape[0] // 2] = True  # the methods look at the upper half only
            for k, v in mask_quality(m, is_static(labels), is_dynamic(labels), region).items():
                total[k] = total.get(k, 0) + v
        out.update({k: (None if np.isnan(v) else v) for k, v in quality_ratios(total).items()})
    return out


def run_method(cfg: DictConfig, layout: Layout, rect: Rectified, name: str) -> None:
    method_cfg = method_config(cfg, name)
    if method_cfg.impl is None:
        raise StageError(f"method {name!r} generates no masks")
    method = instantiate(method_cfg.impl, _convert_="all")
    all_masks, all_seconds, all_skipped = {}, {}, []
    with atomic_dir(layout.masks_of(name)) as out:
        for fold in rect.folds:
            masks, table, seconds, skipped = generate(method, rect, fold.train_ids, cfg.dataset.get("max_train_images"),
                                                      cfg.n_jobs, f"{name} fold {fold.index}")
            for image_id in skipped:
                masks.setdefault(image_id, np.zeros((0, *rect.image(image_id).shape[:2]), bool))
            files = {i: f"{IMAGES_DIR}/{i}.png" for i in masks}
            doc = to_coco(masks, files, info={"method": name, "fold": fold.index, "dataset": rect.meta["dataset"],
                                              "skipped": sorted(skipped), "rectified": rect.identity})
            write_json_atomic(out / f"fold{fold.index}.json", doc)
            if table is not None and len(table):
                write_csv_atomic(out / "tables" / f"fold{fold.index}.csv", pd.DataFrame(table))
            all_masks.update(masks)
            all_seconds.update(seconds)
            all_skipped += skipped
        metrics = _metrics(rect, {k: v for k, v in all_masks.items() if k not in set(all_skipped)}, all_seconds, all_skipped)
        write_json_atomic(out / "metrics.json", metrics)
        write_json_atomic(out / PROVENANCE_JSON, {"rectified": rect.identity})
        rect.check_unchanged()  # a rectify meanwhile: publish nothing
        write_bytes_atomic(out / "gallery.png", encode_png(_gallery(rect, all_masks, name)))
    quality = ", ".join(f"{k} {metrics[k]:.2f}" for k in ("precision", "recall", "dynamic_fraction") if metrics.get(k) is not None)
    print(f"{name}: {metrics['n_masks']} masks on {metrics['n_images']} images ({metrics['masks_per_image']:.2f}/image, "
          f"{metrics['seconds_per_image']:.2f} s/image) {quality}")


def run(cfg: DictConfig) -> None:
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified)
    for name in selected_methods(cfg):
        run_method(cfg, layout, rect, name)


main = stage_main(run)

if __name__ == "__main__":
    main()
