"""Stage `infer`: each fold's detector on the images of that fold's evaluation pairs.

``python -m stages.infer +method=optflow``. Writes ``<results>/<dataset>/detections/<method>/fold<k>.json``
(image id -> scores, boxes, RLE masks at the evaluation resolution, and the seconds the network took on that one
image) filtered as in the study (``conf/infer.yaml``), and ``gallery.png``: map | query pairs with detections.
"""

from __future__ import annotations

import time

import numpy as np
import torch
from omegaconf import DictConfig

from landmarks.artifacts import Layout, require
from landmarks.artifacts.atomic import atomic_dir, write_bytes_atomic, write_json_atomic
from landmarks.artifacts.rectified import PROVENANCE_JSON, Rectified, read_provenance
from landmarks.data.imageio import encode_png
from landmarks.detect.infer import detect
from landmarks.detect.rle import detections_from_dict, detections_to_dict
from landmarks.detect.weights import WeightsError, load_state_dict
from landmarks.evaluate.gallery import label, overlay_masks, tile
from stages.cli import StageError, layout_of, selected_methods, stage_main
from stages.train import build_model

GALLERY_PAIRS = 6


def load_detector(cfg: DictConfig, path):
    require(path, "python -m stages.train")
    # Built exactly as for training (same pretrained layout, e.g. frozen batch norm), then the trained weights.
    model = build_model(cfg)
    try:
        model.load_state_dict(load_state_dict(path))
    except WeightsError as exc:
        raise StageError(str(exc)) from None
    except RuntimeError as exc:
        raise StageError(f"{path}: checkpoint does not fit the configured model ({str(exc).splitlines()[0]})") from None
    return model.eval()


def run_method(cfg: DictConfig, layout: Layout, rect: Rectified, name: str) -> None:
    pairs = {p.pair_id: p for p in rect.pairs}
    models = layout.model_of(name)
    if models.is_dir():
        rect.check_made_from(models, read_provenance(models), f"python -m stages.train +method={name}")
    seconds, counts = [], []
    with atomic_dir(layout.detections_of(name)) as out:
        gallery_rows = []
        for fold in rect.folds:
            model = load_detector(cfg, layout.model_of(name) / f"fold{fold.index}.pt")
            fold_pairs = [pairs[i] for i in fold.eval_pair_ids]
            ids = sorted({i for p in fold_pairs for i in (p.map_id, p.query_id)})
            found = {}
            for image_id in ids:
                image = rect.eval_image(image_id)
                t0 = time.perf_counter()
                (det,) = detect(model, [image], min_score=cfg.infer.min_score,
                                max_area_fraction=cfg.infer.max_area_fraction, mask_threshold=cfg.infer.mask_threshold,
                                precision=cfg.infer.precision)
                dt = time.perf_counter() - t0
                seconds.append(dt)
                counts.append(len(det))
                found[image_id] = {**detections_to_dict(det), "seconds": dt}
            write_json_atomic(out / f"fold{fold.index}.json", found)
            for p in fold_pairs[:: max(1, len(fold_pairs) // GALLERY_PAIRS)][: GALLERY_PAIRS // len(rect.folds) + 1]:
                gallery_rows.append([_overlay(rect, p.map_id, found, "map"), _overlay(rect, p.query_id, found, "query")])
        write_bytes_atomic(out / "gallery.png", encode_png(tile(gallery_rows[:GALLERY_PAIRS])))
        write_json_atomic(out / PROVENANCE_JSON, {"rectified": rect.identity})
        rect.check_unchanged()  # a rectify meanwhile: publish nothing
    print(f"{name}: {np.mean(counts):.2f} detections/image over {len(counts)} images, {1e3 * np.mean(seconds):.0f} ms/image")


def _overlay(rect: Rectified, image_id: str, found: dict, role: str) -> np.ndarray:
    det = detections_from_dict(found[image_id])
    return label(overlay_masks(rect.eval_image(image_id), det.masks), f"{role} {image_id}: {len(det)}")


def run(cfg: DictConfig) -> None:
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified)
    torch.set_num_threads(int(cfg.infer.threads))
    for name in selected_methods(cfg):
        run_method(cfg, layout, rect, name)


main = stage_main(run)

if __name__ == "__main__":
    main()
