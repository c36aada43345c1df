"""Stage `collect_metrics`: the mask-quality and detector-training figures of every method, in one DVC metrics file.

Reads ``<results>/<dataset>/masks/<method>/metrics.json`` and ``models/<method>/metrics.json`` (written by
generate_masks and train) and writes ``<results>/<dataset>/method_metrics.json`` (``pipeline.layout.method_metrics``):
``{"masks": {method: {...}}, "detector": {method: {fold: {...}}}}``, so that `dvc metrics show` and
`dvc metrics diff` compare mask precision/recall and validation mAP between experiments like the scores.
"""

from __future__ import annotations

import json

from omegaconf import DictConfig

from landmarks.artifacts import require
from landmarks.artifacts.atomic import write_json_atomic
from stages.cli import StageError, layout_of, selected_methods, stage_main

MASK_KEYS = ("precision", "recall", "dynamic_fraction", "masks_per_image", "seconds_per_image",
             "area_fraction_over_third", "n_images")
TRAIN_KEYS = ("bbox_map", "segm_map", "bbox_map_50", "segm_map_50")


def read_json(path):
    require(path, "dvc repro")
    try:
        return json.loads(path.read_text())
    except ValueError as exc:
        raise StageError(f"{path}: unreadable metrics ({exc})") from None


def run(cfg: DictConfig) -> None:
    layout = layout_of(cfg)
    out = {"masks": {}, "detector": {}}
    for method in selected_methods(cfg):
        masks = read_json(layout.masks_of(method) / "metrics.json")
        out["masks"][method] = {k: masks[k] for k in MASK_KEYS if masks.get(k) is not None}
        if "area_fraction" in masks:
            out["masks"][method]["area_fraction_median"] = masks["area_fraction"]["median"]
        models = read_json(layout.model_of(method) / "metrics.json")
        out["detector"][method] = {
            fold: {"seconds_per_epoch": m["seconds_per_epoch"], **{k: m["final"][k] for k in TRAIN_KEYS if k in m["final"]}}
            for fold, m in models.items()
        }
    path = layout.method_metrics
    write_json_atomic(path, out)
    print(f"collect_metrics -> {path}")


main = stage_main(run)

if __name__ == "__main__":
    main()
