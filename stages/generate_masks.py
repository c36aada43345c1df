"""Stage `generate_masks`: discover landmark masks on each fold's training images with one unsupervised method.

``python -m stages.generate_masks +method=autodidact32`` (or every method of the pipeline without ``+method``).
Writes ``<results>/<dataset>/masks/<method>/``: ``fold<k>.json`` (COCO instance masks, RLE, working resolution),
``tables/fold<k>.csv`` (a method's per-job table, e.g. Temporal's FreMEn parameters), ``metrics.json`` (masks
per image, seconds per image, mask-area distribution and, where the dataset has ground-truth labels, mask
precision / recall / dynamic fraction) and ``gallery.png``.
"""

from __future__ import annotations

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from landmarks.artifacts import Layout
from landmarks.artifacts.atomic import atomic_dir, write_bytes_atomic, write_csv_atomic, write_json_atomic
from landmarks.artifacts.commands import dataset_args, no_detector_line
from landmarks.artifacts.rectified import IMAGES_DIR, PROVENANCE_JSON, Rectified
from landmarks.artifacts.timings import MASK_TIMING_KEYS, split
from landmarks.data.imageio import encode_png
from landmarks.masks.coco import to_coco
from landmarks.masks.generate import generate_masks
from stages.cli import (
    StageError,
    build_component,
    component,
    layout_of,
    selected_methods,
    stage_main,
    task_overrides,
)


def method_config(cfg: DictConfig, name: str) -> DictConfig:
    """The method's config with the dataset's overrides for it (``dataset.method_overrides.<name>``) merged in."""
    method = component(cfg, "method", name)
    overrides = cfg.dataset.get("method_overrides", {}) or {}
    if name in overrides:
        method = OmegaConf.merge(method, {"impl": overrides[name]})
    return method


def run_method(cfg: DictConfig, layout: Layout, rect: Rectified, name: str) -> None:
    method_cfg = method_config(cfg, name)
    if method_cfg.impl is None:
        raise StageError(no_detector_line(name, cfg.pipeline.methods))
    method = build_component(method_cfg.impl)
    with atomic_dir(layout.masks_of(name)) as out:
        result = generate_masks(method, rect, name, cfg.dataset.get("max_train_images"), cfg.n_jobs)
        for fold in result.folds:
            files = {i: f"{IMAGES_DIR}/{i}.png" for i in fold.masks}
            doc = to_coco(fold.masks, files, info={"method": name, "fold": fold.index, "dataset": rect.meta["dataset"],
                                                   "skipped": sorted(fold.skipped), "rectified": rect.identity})
            write_json_atomic(out / f"{layout.fold(fold.index)}.json", doc)
            if fold.table is not None and len(fold.table):
                write_csv_atomic(out / layout.names["tables"] / f"{layout.fold(fold.index)}.csv", pd.DataFrame(fold.table))
        metrics, seconds = split(result.metrics, MASK_TIMING_KEYS)
        write_json_atomic(out / layout.names["metrics"], metrics)
        write_json_atomic(out / PROVENANCE_JSON, {"rectified": rect.identity})
        write_bytes_atomic(out / layout.names["gallery"], encode_png(result.gallery))
        rect.check_unchanged()  # a rectify meanwhile: publish nothing
        write_json_atomic(layout.masks_timing(name), seconds)  # apart: the masks folder's bytes reproduce
    m = result.metrics
    quality = ", ".join(f"{k} {m[k]:.2f}" for k in ("precision", "recall", "dynamic_fraction") if m.get(k) is not None)
    print(f"{name}: {m['n_masks']} masks on {m['n_images']} images ({m['masks_per_image']:.2f}/image, "
          f"{m['seconds_per_image']:.2f} s/image) {quality}")


def run(cfg: DictConfig) -> None:
    if cfg.get("method") is not None and cfg.method.impl is None:  # before any input is read
        raise StageError(no_detector_line(cfg.method.name, cfg.pipeline.methods))
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified, dataset_args(task_overrides(), cfg.dataset.name))
    for name in selected_methods(cfg):
        run_method(cfg, layout, rect, name)


main = stage_main(run)

if __name__ == "__main__":
    main()
