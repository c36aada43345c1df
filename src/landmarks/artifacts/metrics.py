"""The per-method figures in one file (``pipeline.layout.method_metrics``, a DVC metrics file): mask quality from
each method's masks folder, detector training results from its models folder, so that `dvc metrics show` and
`dvc metrics diff` compare mask precision/recall and validation mAP between experiments like the scores. No seconds:
they are the stages' timing files', so this file's hash changes only when a figure does."""

from __future__ import annotations

import json
import statistics
from pathlib import Path

from landmarks.artifacts.errors import ArtifactError, require
from landmarks.artifacts.layout import Layout

MASK_KEYS = ("precision", "recall", "dynamic_fraction", "instance_recall", "masks_per_image", "area_fraction_over_third",
             "n_images")
TRAIN_KEYS = ("bbox_map", "segm_map", "bbox_map_50", "segm_map_50")


def read_metrics(path: Path, produced_by: str) -> dict:
    """A metrics.json; one line naming it (and ``produced_by``, the command that writes it) when it is missing or
    unreadable."""
    require(path, produced_by)
    try:
        return json.loads(path.read_text())
    except ValueError as exc:
        raise ArtifactError(f"{path}: unreadable metrics ({exc})") from None


def fold_metrics(doc: dict) -> dict:
    """A models folder's ``metrics.json`` reduced to what is compared: per fold the final validation mAP
    (``TRAIN_KEYS``) and, where training recorded it, the same per condition of the validation
    images (``by_condition``)."""
    out = {}
    for fold, m in doc.items():
        row = {k: m["final"][k] for k in TRAIN_KEYS if k in m["final"]}
        by_condition = {c: {k: v[k] for k in TRAIN_KEYS if k in v} for c, v in m.get("final_by_condition", {}).items()}
        if by_condition:
            row["by_condition"] = by_condition
        out[fold] = row
    return out


def over_seeds(per_seed: dict[str, dict]) -> dict:
    """Each ``TRAIN_KEYS`` metric averaged over a seed's folds, then mean (and sd, with two seeds or more) over the
    seeds; ``per_seed``: seed label -> ``fold_metrics``."""
    out = {}
    for k in TRAIN_KEYS:
        values = [statistics.fmean(f[k] for f in folds.values()) for folds in per_seed.values()
                  if folds and all(k in f for f in folds.values())]
        if values:
            out[k] = {"mean": statistics.fmean(values), **({"sd": statistics.stdev(values)} if len(values) > 1 else {})}
    return out


def method_metrics(layout: Layout, methods: list[str], seeds: list[int] | None = None) -> dict:
    """``{"masks": {method: {...}}, "detector": {method: {"seed<s>": {fold: {...}}}}, "detector_over_seeds":
    {method: {metric: {"mean", "sd"}}}}`` of ``methods`` over the training ``seeds`` (default: the layout's)."""
    seeds = [layout.seed] if seeds is None else [int(s) for s in seeds]
    out = {"masks": {}, "detector": {}, "detector_over_seeds": {}}
    name = layout.names["metrics"]
    for method in methods:
        masks = read_metrics(layout.masks_of(method) / name, f"python -m stages.generate_masks +method={method}")
        out["masks"][method] = {k: masks[k] for k in MASK_KEYS if masks.get(k) is not None}
        if "area_fraction" in masks:
            out["masks"][method]["area_fraction_median"] = masks["area_fraction"]["median"]
        per_seed = {f"seed{s}": fold_metrics(read_metrics(layout.for_seed(s).model_of(method) / name,
                                                          f"python -m stages.train +method={method} seed={s}"))
                    for s in seeds}
        out["detector"][method] = per_seed
        out["detector_over_seeds"][method] = over_seeds(per_seed)
    return out
