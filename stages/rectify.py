"""Stage `rectify`: load a dataset, split it, undistort and resize every image to the working resolution.

Writes ``<results>/<dataset>/rectified/``: images/<id>.png (working resolution), labels/<id>.png (ground-truth
object labels, synthetic world only), records.csv, pairs.csv (gt_px at the evaluation width), folds.json, meta.json.
Where the dataset's images have condition labels (the loader's own, or ``dataset.conditions``: a rule of the time,
see landmarks.data.conditions), records.csv gets a ``condition`` column and pairs.csv ``map_condition``,
``query_condition``, ``condition`` ("<map>-<query>", e.g. night-day) and ``cross`` (the two differ).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from hydra.utils import instantiate
from joblib import Parallel, delayed
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from landmarks.data.conditions import image_conditions, pair_conditions
from landmarks.data.imageio import encode_png
from landmarks.data.rectify import Calibration, eval_scale, rectify_image, working_size
from landmarks.data.records import Dataset
from landmarks.data.split import check_folds

from stages.common import Layout, atomic_dir, resolve_path, stage_main, write_bytes_atomic, write_csv_atomic, write_json_atomic
from stages.rectified import FOLDS_JSON, IMAGES_DIR, LABELS_DIR, META_JSON, PAIRS_CSV, RECORDS_CSV


def load_dataset(cfg: DictConfig) -> Dataset:
    loader = OmegaConf.to_container(cfg.dataset.loader, resolve=True)
    if "root" in loader:
        loader["root"] = str(resolve_path(loader["root"]))
    return instantiate(loader)


def _rectify_chunk(dataset: Dataset, ids: list[str], size, calibration, out_dir) -> int:
    for image_id in ids:
        img = rectify_image(dataset.read_image(image_id), size, calibration)
        write_bytes_atomic(out_dir / IMAGES_DIR / f"{image_id}.png", encode_png(img))
        if dataset.read_labels is not None:
            labels = rectify_labels(dataset.read_labels(image_id), size)
            write_bytes_atomic(out_dir / LABELS_DIR / f"{image_id}.png", encode_png(labels.astype(np.uint16)))
    return len(ids)


def rectify_labels(labels: np.ndarray, size) -> np.ndarray:
    """Labels are resized by nearest neighbour: an object id is never blended into another."""
    import cv2

    if (labels.shape[1], labels.shape[0]) == tuple(size):
        return labels
    return cv2.resize(labels.astype(np.uint16), size, interpolation=cv2.INTER_NEAREST)


def run(cfg: DictConfig) -> None:
    dataset = load_dataset(cfg)
    folds = instantiate(cfg.dataset.split)(dataset)
    check_folds(dataset, folds)
    size = working_size(dataset.width, dataset.height, cfg.rectify.width, cfg.rectify.height)
    calibration = Calibration(**cfg.dataset.calibration) if cfg.dataset.get("calibration") else None
    scale = eval_scale(dataset.width, size[0], cfg.rectify.pyramid_levels)
    layout = Layout.of(cfg)
    rule = cfg.dataset.get("conditions")
    conditions = image_conditions(dataset, instantiate(rule) if rule else None)

    # Chunks by place keep a synthetic place's scenery cached in one worker.
    by_place: dict[int, list[str]] = {}
    for r in dataset.records:
        by_place.setdefault(r.place, []).append(r.image_id)
    with atomic_dir(layout.rectified) as out:
        jobs = (delayed(_rectify_chunk)(dataset, ids, size, calibration, out) for ids in by_place.values())
        with tqdm(total=len(dataset.records), desc=f"rectify {dataset.name}", unit="img") as bar:
            for n in Parallel(n_jobs=cfg.n_jobs, return_as="generator")(jobs):
                bar.update(n)
        records = pd.DataFrame([r.__dict__ for r in dataset.records])
        pairs = pd.DataFrame([p.__dict__ for p in dataset.pairs], columns=["pair_id", "map_id", "query_id", "gt_px"])
        pairs["gt_source_px"] = pairs["gt_px"]
        pairs["gt_px"] = pairs["gt_source_px"] * scale
        if conditions is not None:  # per image, and per pair "<map>-<query>" (score and report break down by it)
            records["condition"] = [conditions[r.image_id] for r in dataset.records]
            m, q, label, cross = pair_conditions(dataset.pairs, conditions)
            pairs["map_condition"], pairs["query_condition"], pairs["condition"], pairs["cross"] = m, q, label, cross
        write_csv_atomic(out / RECORDS_CSV, records)
        write_csv_atomic(out / PAIRS_CSV, pairs)
        write_json_atomic(out / FOLDS_JSON, [
            {"index": f.index, "train_ids": list(f.train_ids), "eval_pair_ids": list(f.eval_pair_ids)} for f in folds
        ])
        eval_width = int(np.ceil(size[0] / 2 ** cfg.rectify.pyramid_levels))
        write_json_atomic(out / META_JSON, {
            "dataset": dataset.name,
            "source_size": [dataset.width, dataset.height],
            "working_size": list(size),
            "eval_width": eval_width,
            "pyramid_levels": int(cfg.rectify.pyramid_levels),
            "gt_scale_source_to_eval": scale,
            "n_images": len(dataset.records),
            "n_places": len(dataset.places),
            "n_traversals": len(dataset.traversals),
            "n_pairs": len(dataset.pairs),
            "n_eval_pairs": sum(len(f.eval_pair_ids) for f in folds),
            "has_ground_truth": dataset.has_ground_truth,  # False: pairs to align, not to score (gt_px empty)
            "n_folds": len(folds),
            "has_labels": dataset.read_labels is not None,
            # The configured root, not the resolved absolute path: outputs must not depend on the clone's location.
            "source": cfg.dataset.loader.get("root"),
            # Scalars only: a loader's meta may hold objects (the synthetic world) and absolute paths.
            "source_meta": {k: v for k, v in dataset.meta.items() if k != "source" and isinstance(v, (int, float, str, bool))},
        })
    print(f"rectified {len(dataset.records)} images of {dataset.name} to {size[0]}x{size[1]} -> {layout.rectified}")


main = stage_main(run)

if __name__ == "__main__":
    main()
