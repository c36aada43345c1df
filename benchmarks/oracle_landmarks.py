"""Landmark aligners fed the synthetic world's own static instances instead of a detector's: how far perfect
landmarks would take them, and how far a detector trained on them does.

    PYTHONPATH=src:. python benchmarks/oracle_landmarks.py [--trained] [--aligners steered sift_masked fused] \
        [pipeline.results=/path/to/results ...]
    PYTHONPATH=src python benchmarks/versus_sift.py <results>/synthetic --combinations world-steered ...

The mask methods' masks cover the world's static structure poorly (precision about 0.4 against its labels), and the
detectors reproduce them poorly: two limits in series. This benchmark removes both. For every evaluation image it
takes the static instances of the rendered label image (``landmarks.detect.world_labels.static_instances``: each
building, lamp post, sign pole, tree and the skyline; at least ``--min-area`` of the image and at most
``infer.max_area_fraction``, as the infer stage keeps) as detections with score 1, runs each aligner on every
evaluation pair with them (``landmarks.align.pairs.align_pairs``, the align stage's loop), and writes the align
stage's table as ``<results>/synthetic/seeds/<seed>/alignment/world-<aligner>.csv`` for ``versus_sift.py``.
``world`` is not a mask method: no stage reads these files.

With ``--trained`` the static instances are training targets instead: on the training images a mask method used
(``--like``'s masks, so the same images), they are written as the masks of method ``worldtrained``, a detector is
trained on them and run on the evaluation images by the train and infer stages' library calls (the configured
``train``, ``model``, ``infer`` and seed), and the aligners use its detections (``worldtrained-<aligner>.csv``):
supervised with the world's labels, the best a mask method could hand the detector.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from tqdm import tqdm

from landmarks.align.pairs import align_pairs, alignment_line
from landmarks.artifacts.alignments import write_alignment
from landmarks.artifacts.atomic import atomic_dir, write_json_atomic
from landmarks.artifacts.detections import load_detections
from landmarks.artifacts.layout import Combination
from landmarks.artifacts.rectified import IMAGES_DIR, PROVENANCE_JSON, Rectified
from landmarks.data.synthetic import is_static
from landmarks.detect.infer_folds import InferenceSettings, detect_method
from landmarks.detect.train_folds import TrainingSettings, load_masks, train_method
from landmarks.detect.world_labels import static_instances
from landmarks.masks.coco import to_coco
from landmarks.types.detections import Detections
from stages.cli import layout_of, resolve_path
from stages.detector_glue import detector_spec

CONFIG_DIR = str(Path(__file__).resolve().parents[1] / "conf")


def world_detections(rect: Rectified, min_area: float, max_area: float) -> dict:
    """fold -> image id -> (Detections of the static instances, 0 s) for every evaluation image."""
    cache, out = {}, {}
    for fold in rect.folds:
        ids = rect.fold_eval_image_ids(fold)
        for image_id in tqdm(ids, desc=f"world labels fold {fold.index}", leave=False):
            if image_id not in cache:
                masks = static_instances(rect.labels(image_id), is_static, rect.eval_shape, min_area, max_area)
                cache[image_id] = (Detections.from_masks(masks), 0.0)
        out[fold.index] = {i: cache[i] for i in ids}
    return out


def trained_detections(cfg, layout, rect: Rectified, like: str, min_area: float, max_area: float) -> dict:
    """Train a detector on the static instances of ``like``'s training images, detect with it; its detections."""
    import torch
    from omegaconf import OmegaConf

    with atomic_dir(layout.masks_of("worldtrained")) as out:
        for fold in rect.folds:
            stem = layout.fold(fold.index)
            ids = sorted(load_masks(layout.masks_of(like) / f"{stem}.json", rect))
            w, h = rect.meta["working_size"]
            masks = {i: static_instances(rect.labels(i), is_static, (h, w), min_area, max_area)
                     for i in tqdm(ids, desc=f"world masks fold {fold.index}", leave=False)}
            doc = to_coco(masks, {i: f"{IMAGES_DIR}/{i}.png" for i in ids},
                          info={"method": "worldtrained", "fold": fold.index, "rectified": rect.identity})
            write_json_atomic(out / f"{stem}.json", doc)
        write_json_atomic(out / PROVENANCE_JSON, {"rectified": rect.identity})
    torch.set_num_threads(int(cfg.train.threads))
    settings = TrainingSettings.of(OmegaConf.to_container(cfg.train, resolve=True),
                                   OmegaConf.to_container(cfg.model, resolve=True), cfg.seed,
                                   resolve_path(cfg.train.checkpoints))
    for fold, r in train_method(layout, rect, "worldtrained", detector_spec(cfg), settings).items():
        print(f"worldtrained {fold}: {r['n_train']} train / {r['n_val']} val images, validation mAP box "
              f"{r['final'].get('bbox_map', float('nan')):.3f} / mask {r['final'].get('segm_map', float('nan')):.3f}",
              flush=True)
    i = cfg.infer
    torch.set_num_threads(int(i.threads))
    inference = InferenceSettings(float(i.min_score), float(i.max_area_fraction), float(i.mask_threshold),
                                  str(i.precision))
    print(detect_method(layout, rect, "worldtrained", detector_spec(cfg), inference).line("worldtrained"), flush=True)
    return load_detections(layout.detections_of("worldtrained"), rect)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--aligners", nargs="+", default=["steered", "sift_masked", "fused"])
    parser.add_argument("--trained", action="store_true", help="train a detector on the instances; use its detections")
    parser.add_argument("--like", default="autodidact64", help="--trained: the method whose training images to use")
    parser.add_argument("--min-area", type=float, default=0.001, help="smallest instance, fraction of the image")
    parser.epilog = "Hydra overrides (key=value, e.g. pipeline.results=/path/results) may come anywhere."
    argv = sys.argv[1:]
    overrides = [a for a in argv if "=" in a and not a.startswith("-")]
    args = parser.parse_args([a for a in argv if a not in overrides])
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=["dataset=synthetic", *overrides])
        aligner_cfgs = {a: compose(config_name="config", overrides=["dataset=synthetic", f"+aligner={a}",
                                                                     *overrides]).aligner for a in args.aligners}
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified)
    if not rect.has_labels():
        raise SystemExit(f"{layout.rectified}: no label images (only the synthetic world has them)")
    max_area = float(cfg.infer.max_area_fraction)
    if args.trained:
        method, detections = "worldtrained", trained_detections(cfg, layout, rect, args.like, args.min_area, max_area)
    else:
        method, detections = "world", world_detections(rect, args.min_area, max_area)
    for name, aligner_cfg in aligner_cfgs.items():
        frame = align_pairs(rect, instantiate(aligner_cfg.impl, _convert_="all"), detections, desc=f"{method}-{name}")
        out, _ = write_alignment(layout, Combination(method, name), frame)
        print(alignment_line(f"{method}-{name}", frame, out), flush=True)


if __name__ == "__main__":
    main()
