"""The per-method figures in one file (``pipeline.layout.method_metrics``, a DVC metrics file): mask quality from
each method's masks folder, detector training results from its models folder, so that `dvc metrics show` and
`dvc metrics diff` compare mask precision/recall and validation mAP between experiments like the scores."""

from __future__ import annotations

import json
from pathlib import Path

from landmarks.artifacts.errors import ArtifactError, require
from landmarks.artifacts.layout import Layout

MASK_KEYS = ("precision", "recall", "dynamic_fraction", "masks_per_image", "seconds_per_image",
             "area_fraction_over_third", "n_images")
TRAIN_KEYS = ("bbox_map", "segm_map", "bbox_map_50", "segm_map_50")


def read_metrics(path: Path) -> dict:
    """A metrics.json; one line naming it when it is missing or unreadable."""
    require(path, "dvc repro")
    try:
        return json.loads(path.read_text())
    except ValueError as exc:
        raise ArtifactError(f"{path}: unreadable metrics ({exc})") from None


def method_metrics(layout: Layout, methods: list[str]) -> dict:
    """``{"masks": {method: {...}}, "detector": {method: {fold: {...}}}}`` of ``methods`` (the layout's seed)."""
    out = {"masks": {}, "detector": {}}
    name = layout.names["metrics"]
    for method in methods:
        masks = read_metrics(layout.masks_of(method) / name)
        out["masks"][method] = {k: masks[k] for k in MASK_KEYS if masks.get(k) is not None}
        if "area_fraction" in masks:
            out["masks"][method]["area_fraction_median"] = masks["area_fraction"]["median"]
        models = read_metrics(layout.model_of(method) / name)
        out["detector"][method] = {
            fold: {"seconds_per_epoch": m["seconds_per_epoch"], **{k: m["final"][k] for k in TRAIN_KEYS if k in m["final"]}}
            for fold, m in models.items()
        }
    return out
