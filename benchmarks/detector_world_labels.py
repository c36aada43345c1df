"""The synthetic world's detectors scored against the world's own labels, not against their mask method's masks.

    PYTHONPATH=src:. python benchmarks/detector_world_labels.py [--methods autodidact32 ...] [--seeds 0 1 2] \
        [--mask-images 200] [pipeline.results=/path/to/results ...]

For each method and seed it reads the infer stage's detections on the evaluation images (each fold's detector on its
own evaluation pairs' map and query images; score >= ``infer.min_score`` and the area filter applied, as the
aligners get them) and scores them with ``landmarks.detect.world_labels`` against the static instances of the
rendered label images (every building, lamp post, sign pole, tree and the skyline; at least ``--min-area`` of the
image and at most ``infer.max_area_fraction``): COCO mAP, share of detected area on static structure and on cars
and people, one-to-one instance recall at mask IoU 0.5, overall and per light condition of the images. The row
``masks`` scores the method's own masks (score 1) on up to ``--mask-images`` of its training images the same way:
what a detector that reproduced its pseudo-labels exactly would reach. Overrides are Hydra overrides of the config.
Prints one markdown table.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir
from tqdm import tqdm

from landmarks.artifacts.detections import load_detections
from landmarks.artifacts.rectified import Rectified
from landmarks.data.synthetic import is_dynamic, is_static
from landmarks.detect.preprocess import downsample_masks
from landmarks.detect.train_folds import load_masks
from landmarks.detect.world_labels import labels_at, score_against_labels, static_instances
from landmarks.types.detections import Detections
from stages.cli import layout_of

CONFIG_DIR = str(Path(__file__).resolve().parents[1] / "conf")


class Truths:
    """Ground truth per image id at the evaluation size, computed once and shared by every method and seed."""

    def __init__(self, rect: Rectified, min_area: float, max_area: float):
        self.rect, self.shape, self.min_area, self.max_area, self._cache = rect, rect.eval_shape, min_area, max_area, {}

    def of(self, image_id: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if image_id not in self._cache:
            labels = self.rect.labels(image_id)
            small = labels_at(labels, self.shape)
            self._cache[image_id] = (static_instances(labels, is_static, self.shape, self.min_area, self.max_area),
                                     is_static(small), is_dynamic(small))
        return self._cache[image_id]


def score(detections: list[Detections], ids: list[str], truths: Truths, conditions: dict) -> dict:
    """Overall and per-condition scores of detections on images ``ids``."""
    def on(idx):
        t = [truths.of(ids[i]) for i in idx]
        return score_against_labels([detections[i] for i in idx], [x[0] for x in t], [x[1] for x in t],
                                    [x[2] for x in t])
    out = {"all": on(range(len(ids)))}
    for c in sorted({conditions.get(i, "?") for i in ids}):
        out[c] = on([k for k, i in enumerate(ids) if conditions.get(i, "?") == c])
    return out


def detector_rows(cfg, method: str, seed: int, truths: Truths) -> dict:
    layout = layout_of(cfg, seed=seed)
    rect = truths.rect
    by_fold = load_detections(layout.detections_of(method), rect)
    detections, ids = [], []
    for fold in rect.folds:
        for image_id in rect.fold_eval_image_ids(fold):
            detections.append(by_fold[fold.index][image_id][0])
            ids.append(image_id)
    return score(detections, ids, truths, rect.conditions or {})


def mask_rows(cfg, method: str, truths: Truths, max_images: int) -> dict:
    layout = layout_of(cfg)
    rect = truths.rect
    masks = {}
    for fold in rect.folds:
        masks.update(load_masks(layout.masks_of(method) / f"{layout.fold(fold.index)}.json", rect))
    ids = sorted(masks)
    ids = [ids[i] for i in np.unique(np.linspace(0, len(ids) - 1, min(max_images, len(ids))).astype(int))]
    detections = [Detections.from_masks(downsample_masks(masks[i], truths.shape)) for i in ids]
    return score(detections, ids, truths, rect.conditions or {})


def print_rows(name: str, seed, result: dict) -> None:
    for cond, r in result.items():
        if not r.get("n_images"):
            continue
        print(f"| {name} | {seed} | {cond} | {r['n_images']} | {r['detections_per_image']:.2f} | "
              f"{r['instances_per_image']:.2f} | {r['bbox_map']:.3f} | {r['segm_map']:.3f} | {r['segm_map_50']:.3f} | "
              f"{r['recall']:.3f} | {r['on_static']:.3f} | {r['on_dynamic']:.3f} |", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", nargs="+", default=["autodidact32", "autodidact64", "optflow", "temporal"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--mask-images", type=int, default=200, help="training images for the masks row (0: none)")
    parser.add_argument("--min-area", type=float, default=0.001, help="smallest instance, fraction of the image")
    parser.epilog = "Hydra overrides (key=value, e.g. pipeline.results=/path/results) may come anywhere."
    argv = sys.argv[1:]
    overrides = [a for a in argv if "=" in a and not a.startswith("-")]  # apart: --seeds would swallow them
    args = parser.parse_args([a for a in argv if a not in overrides])
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=["dataset=synthetic", *overrides])
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified)
    if not rect.has_labels():
        raise SystemExit(f"{layout.rectified}: no label images (only the synthetic world has them)")
    truths = Truths(rect, args.min_area, float(cfg.infer.max_area_fraction))
    print("| method | seed | images | n | detections / image | static instances / image | bbox mAP | segm mAP "
          "| segm mAP@50 | instance recall@0.5 | area on static | area on dynamic |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for method in tqdm(args.methods, desc="methods", leave=False):
        if args.mask_images:
            print_rows(f"{method} masks", "-", mask_rows(cfg, method, truths, args.mask_images))
        for seed in args.seeds:
            print_rows(f"{method} detector", seed, detector_rows(cfg, method, seed, truths))


if __name__ == "__main__":
    main()
