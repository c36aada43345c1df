"""Detector quality on a validation set large enough to mean something: each fold's detector against the masks of
the images it never trained on (the other folds' masked images), pooled over the folds.

    PYTHONPATH=src:. python benchmarks/detector_crossval.py stromovka --method autodidact64 [--seeds 0 1 2] \
        [--label pooled-start] [pipeline.results=/path/to/results ...]

The training stage validates each fold on the 10 % of its own masked images it held out: on a small real set that is
2-6 images, whose mAP means little. Masks (the method's own pseudo-labels) exist on every fold's training images,
and on a set with folds over places or traversals most of them are images another fold never saw. For fold ``f``
the held-out images are those masked in any other fold but not in ``f`` (an image in several other folds keeps the
masks of the lowest); the fold's detector is evaluated on them with the training code's own COCO mAP
(``landmarks.detect.metrics``), and the predictions of every fold are pooled into one mAP over all of them, overall
and per condition label of the images (``Rectified.conditions``). Detections per image count those the infer stage
keeps (score >= ``infer.min_score``, before its area filter). The last column repeats the training's own validation
mAP (``metrics.json``, mean over folds) for comparison. Overrides are Hydra overrides of the config (for example
``pipeline.results=...``); the detector is built as the infer stage builds it. Prints one markdown table.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_dir

from landmarks.artifacts.rectified import Rectified
from landmarks.detect.detector import load_detector
from landmarks.detect.infer import predict
from landmarks.detect.metrics import mean_average_precision, mean_average_precision_by
from landmarks.detect.train_folds import load_masks, training_samples
from stages.cli import layout_of
from stages.detector_glue import detector_spec

CONFIG_DIR = str(Path(__file__).resolve().parents[1] / "conf")
SHOWN = ("bbox_map", "segm_map", "segm_map_50")


def held_out_masks(fold_masks: list[dict]) -> list[dict]:
    """Per fold, {image id: masks} of the images masked in another fold but not in this one (lowest other fold)."""
    out = []
    for f, own in enumerate(fold_masks):
        other = {}
        for g, masks in enumerate(fold_masks):
            if g != f:
                for image_id, m in masks.items():
                    if image_id not in own:
                        other.setdefault(image_id, m)
        out.append(other)
    return out


def evaluate_seed(cfg, method: str, seed: int) -> dict:
    layout = layout_of(cfg, seed=seed)
    rect = Rectified.open(layout.rectified)
    fold_masks = [load_masks(layout.masks_of(method) / f"{layout.fold(f.index)}.json", rect) for f in rect.folds]
    spec = detector_spec(cfg)
    min_score = float(cfg.infer.min_score)
    predictions, targets, ids = [], [], []
    for fold, held in zip(rect.folds, held_out_masks(fold_masks)):
        if not held:
            continue
        model = load_detector(spec, layout.model_of(method) / f"{layout.fold(fold.index)}.pt")
        samples = training_samples(rect, held)
        predictions += predict(model, [image for image, _ in samples], min_score=min_score,
                               precision=str(cfg.infer.precision))
        targets += [m for _, m in samples]
        ids += sorted(held)
    trained = json.loads((layout.model_of(method) / layout.names["metrics"]).read_text())
    conditions = rect.conditions or {}
    labelled = [i for i, image_id in enumerate(ids) if image_id in conditions]
    return {
        "n_images": len(ids),
        "detections_per_image": float(np.mean([len(p) for p in predictions])) if predictions else float("nan"),
        "masks_per_image": float(np.mean([len(t) for t in targets])) if targets else float("nan"),
        "all": mean_average_precision(predictions, targets) if ids else {},
        "by_condition": mean_average_precision_by([predictions[i] for i in labelled], [targets[i] for i in labelled],
                                                  [conditions[ids[i]] for i in labelled]) if labelled else {},
        "own_validation": {k: float(np.mean([m["final"][k] for m in trained.values()])) for k in SHOWN},
        "own_validation_images": int(sum(m.get("n_val", 0) for m in trained.values())),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset")
    parser.add_argument("--method", required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--label", default="", help="a name for this run in the table (e.g. the start)")
    parser.epilog = "Hydra overrides (key=value, e.g. pipeline.results=/path/results) may come anywhere."
    argv = sys.argv[1:]
    overrides = [a for a in argv if "=" in a and not a.startswith("-")]  # apart: --seeds would swallow them
    args = parser.parse_args([a for a in argv if a not in overrides])
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"dataset={args.dataset}", *overrides])
    torch.set_num_threads(int(cfg.infer.threads))
    print(f"| {args.dataset} {args.method} {args.label} | seed | held-out images | detections / image | masks / image "
          f"| bbox mAP | segm mAP | segm mAP@50 | per condition: segm mAP (images) | own validation: images, segm mAP |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---|---|")
    for seed in args.seeds:
        r = evaluate_seed(cfg, args.method, seed)
        a = r["all"]
        conds = ", ".join(f"{c} {v['segm_map']:.3f} ({v['n_val']})" for c, v in r["by_condition"].items())
        print(f"| | {seed} | {r['n_images']} | {r['detections_per_image']:.2f} | {r['masks_per_image']:.2f} | "
              f"{a.get('bbox_map', float('nan')):.3f} | {a.get('segm_map', float('nan')):.3f} | "
              f"{a.get('segm_map_50', float('nan')):.3f} | {conds} | {r['own_validation_images']}, "
              f"{r['own_validation']['segm_map']:.3f} |", flush=True)


if __name__ == "__main__":
    main()
