"""The infer stage's detections: one JSON per fold, image id -> detections, checked against the rectified images."""

from __future__ import annotations

import json
from pathlib import Path

from landmarks.artifacts.errors import require
from landmarks.artifacts.rectified import Rectified, read_provenance
from landmarks.data.records import DataError
from landmarks.types.detections import Detections
from landmarks.types.rle import detections_from_dict


def load_detections(folder: Path, rect: Rectified) -> dict[str, dict[str, tuple[Detections, float]]]:
    """fold index -> image id -> (Detections, seconds of inference) for every evaluation image."""
    if folder.is_dir():
        rect.check_made_from(folder, read_provenance(folder), "python -m stages.infer")
    out = {}
    for fold in rect.folds:
        path = require(folder / f"fold{fold.index}.json", "python -m stages.infer")
        try:
            raw = json.loads(path.read_text())
            out[fold.index] = {k: (detections_from_dict(v), float(v["seconds"])) for k, v in raw.items()}
        except (ValueError, KeyError, TypeError) as exc:
            raise DataError(f"{path}: unreadable detections ({type(exc).__name__}: {exc})") from None
        check_matches_images(path, out[fold.index], fold, rect)
    return out


def check_matches_images(path: Path, detections: dict, fold, rect: Rectified) -> None:
    """Detections must cover every evaluation image of the fold, at the evaluation size (DataError otherwise)."""
    missing = sorted(set(rect.fold_eval_image_ids(fold)) - set(detections))
    if missing:
        raise DataError(f"{path}: no detections for {len(missing)} evaluation images (e.g. {missing[0]}); "
                        "re-run `python -m stages.infer`")
    expected = rect.eval_shape
    for image_id, (dets, _) in detections.items():
        if tuple(dets.image_shape) != expected:
            raise DataError(f"{path}: detections of {image_id} are for a {dets.image_shape[1]}x{dets.image_shape[0]} "
                            f"image, the evaluation images are {expected[1]}x{expected[0]}")
