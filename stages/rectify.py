"""Stage `rectify`: load a dataset, split it, undistort and resize every image to the working resolution.

Writes ``<results>/<dataset>/rectified/``: images/<id>.png (working resolution), labels/<id>.png (ground-truth
object labels, synthetic world only), records.csv, pairs.csv (gt_px at the evaluation width), folds.json, meta.json.
Where the dataset's images have condition labels (the loader's own, or ``dataset.conditions``: a rule of the time,
see landmarks.data.conditions), records.csv gets a ``condition`` column and pairs.csv ``map_condition``,
``query_condition``, ``condition`` ("<map>-<query>", e.g. night-day) and ``cross`` (the two differ).
"""

from __future__ import annotations

import hashlib
import sys

import numpy as np
import pandas as pd
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from joblib import Parallel, delayed
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from landmarks.artifacts.atomic import (
    atomic_dir,
    write_bytes_atomic,
    write_csv_atomic,
    write_json_atomic,
)
from landmarks.artifacts.rectified import (
    FOLDS_JSON,
    IMAGES_DIR,
    LABELS_DIR,
    META_JSON,
    PAIRS_CSV,
    RECORDS_CSV,
    rectified_identity,
    tables_digest,
)
from landmarks.data.conditions import image_conditions, pair_conditions
from landmarks.data.imageio import encode_png
from landmarks.data.records import Dataset
from landmarks.data.rectify import Calibration, eval_scale, pyramid_size, rectify_image, working_size
from landmarks.data.split import check_folds
from stages.cli import StageError, layout_of, resolve_path, stage_main


def load_dataset(cfg: DictConfig) -> Dataset:
    loader = OmegaConf.to_container(cfg.dataset.loader, resolve=True)
    if "root" in loader:
        loader["root"] = str(resolve_path(loader["root"]))
    return instantiate(loader)


def _rectify_chunk(dataset: Dataset, ids: list[str], size, calibration, out_dir) -> dict[str, str]:
    """Rectify ``ids``; the sha256 of each written image (and its labels), for the artifact's identity."""
    digests = {}
    for image_id in ids:
        img = rectify_image(dataset.read_image(image_id), size, calibration)
        data = encode_png(img)
        write_bytes_atomic(out_dir / IMAGES_DIR / f"{image_id}.png", data)
        h = hashlib.sha256(data)
        if dataset.read_labels is not None:
            labels = encode_png(rectify_labels(dataset.read_labels(image_id), size).astype(np.uint16))
            write_bytes_atomic(out_dir / LABELS_DIR / f"{image_id}.png", labels)
            h.update(labels)
        digests[image_id] = h.hexdigest()
    return digests


def _positive_int(value, key: str, allow_none: bool = False, minimum: int = 1) -> int | None:
    """A config value that must be an integer >= ``minimum``; one line naming the key otherwise."""
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise StageError(f"{key}={value!r}: expected an integer >= {minimum}")
    try:
        number = float(value)
    except ValueError:
        raise StageError(f"{key}={value!r}: expected an integer >= {minimum}") from None
    if not np.isfinite(number) or number != int(number) or number < minimum:
        raise StageError(f"{key}={value!r}: expected an integer >= {minimum}")
    return int(number)


def rectify_params(cfg: DictConfig) -> dict:
    """rectify.width / height / pyramid_levels, checked where they are read."""
    r = cfg.rectify
    return {"width": _positive_int(r.get("width"), "rectify.width"),
            "height": _positive_int(r.get("height"), "rectify.height", allow_none=True),
            "pyramid_levels": _positive_int(r.get("pyramid_levels"), "rectify.pyramid_levels", minimum=0)}


def calibration_of(cfg: DictConfig) -> Calibration | None:
    """dataset.calibration: a finite 3x3 camera matrix (positive focal lengths) and 4, 5, 8, 12 or 14 distortion
    coefficients; one line naming the key otherwise."""
    raw = cfg.dataset.get("calibration")
    if not raw:
        return None
    raw = OmegaConf.to_container(raw, resolve=True) if isinstance(raw, DictConfig) else raw
    if not isinstance(raw, dict) or set(raw) != {"camera_matrix", "distortion"}:
        raise StageError(f"dataset.calibration: expected {{camera_matrix: 3x3, distortion: [k1, k2, p1, p2, k3]}}, got {raw!r}")
    try:
        k = np.asarray(raw["camera_matrix"], dtype=np.float64)
    except (ValueError, TypeError):
        raise StageError(f"dataset.calibration.camera_matrix: not a 3x3 matrix of numbers: {raw['camera_matrix']!r}") from None
    if k.shape != (3, 3) or not np.isfinite(k).all() or k[0, 0] <= 0 or k[1, 1] <= 0:
        raise StageError(f"dataset.calibration.camera_matrix: expected a finite 3x3 matrix with positive fx, fy, "
                         f"got {raw['camera_matrix']!r}")
    try:
        d = np.asarray(raw["distortion"], dtype=np.float64).ravel()
    except (ValueError, TypeError):
        raise StageError(f"dataset.calibration.distortion: not a list of numbers: {raw['distortion']!r}") from None
    if d.size not in (4, 5, 8, 12, 14) or not np.isfinite(d).all():
        raise StageError(f"dataset.calibration.distortion: expected 4, 5, 8, 12 or 14 finite coefficients, "
                         f"got {raw['distortion']!r}")
    return Calibration(tuple(map(tuple, k.tolist())), tuple(d.tolist()))


def check_evaluated(dataset: Dataset, folds) -> None:
    """Ground truth given but no pair evaluated (e.g. a split whose evaluation traversals have no pair): an error,
    not a "mean error nan". A recording without ground truth is aligned, not scored: no check."""
    n_eval = sum(len(f.eval_pair_ids) for f in folds)
    if dataset.pairs and dataset.has_ground_truth and n_eval == 0:
        raise StageError(f"{dataset.meta.get('source', dataset.name)}: {len(dataset.pairs)} pairs with ground truth, "
                         f"but the split evaluates none of them (check dataset.split and the map traversal)")


def rectify_labels(labels: np.ndarray, size) -> np.ndarray:
    """Labels are resized by nearest neighbour: an object id is never blended into another."""
    import cv2

    if (labels.shape[1], labels.shape[0]) == tuple(size):
        return labels
    return cv2.resize(labels.astype(np.uint16), size, interpolation=cv2.INTER_NEAREST)


def run(cfg: DictConfig) -> None:
    params = rectify_params(cfg)
    calibration = calibration_of(cfg)
    layout = layout_of(cfg)
    dataset = load_dataset(cfg)
    for warning in dataset.meta.get("warnings", []):
        print(f"warning: {warning}", file=sys.stderr)
    try:
        split = instantiate(cfg.dataset.split)
    except InstantiationException as exc:  # a bad split value: name the key
        raise StageError(f"dataset.split: {exc.__cause__ or exc}") from None
    folds = split(dataset)
    check_folds(dataset, folds)
    check_evaluated(dataset, folds)
    size = working_size(dataset.width, dataset.height, params["width"], params["height"])
    scale = eval_scale(dataset.width, size[0], params["pyramid_levels"])
    rule = cfg.dataset.get("conditions")
    conditions = image_conditions(dataset, instantiate(rule) if rule else None)

    # Chunks by place keep a synthetic place's scenery cached in one worker.
    by_place: dict[int, list[str]] = {}
    for r in dataset.records:
        by_place.setdefault(r.place, []).append(r.image_id)
    with atomic_dir(layout.rectified) as out:
        jobs = (delayed(_rectify_chunk)(dataset, ids, size, calibration, out) for ids in by_place.values())
        digests: dict[str, str] = {}
        with tqdm(total=len(dataset.records), desc=f"rectify {dataset.name}", unit="img") as bar:
            for done in Parallel(n_jobs=cfg.n_jobs, return_as="generator")(jobs):
                digests.update(done)
                bar.update(len(done))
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
        eval_width = pyramid_size(*size, params["pyramid_levels"])[0]
        tables = tables_digest(out)
        identity = rectified_identity(tables, digests, {**params, "size": list(size), "calibration": calibration})
        write_json_atomic(out / META_JSON, {
            # What every later artifact records and is checked against (stages/rectified.py).
            "identity": identity,
            "tables_digest": tables,
            "warnings": list(dataset.meta.get("warnings", [])),
            "dataset": dataset.name,
            "source_size": [dataset.width, dataset.height],
            "working_size": list(size),
            "eval_width": eval_width,
            "pyramid_levels": params["pyramid_levels"],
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
    print(f"rectified {len(dataset.records)} images of {dataset.name} to {size[0]}x{size[1]} -> {layout.rectified} "
          f"(identity {identity})")


main = stage_main(run)

if __name__ == "__main__":
    main()
