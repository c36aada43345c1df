"""Reading the infer stage's detections for the align stage."""

from __future__ import annotations

import json
from pathlib import Path

from landmarks.data.records import DataError
from landmarks.detect.detections import Detections
from landmarks.detect.rle import detections_from_dict

from stages.common import require
from stages.rectified import Rectified


def load_detections(folder: Path, rect: Rectified) -> dict[str, dict[str, tuple[Detections, float]]]:
    """fold index -> image id -> (Detections, seconds of inference) for every evaluation image."""
    out = {}
    for fold in rect.folds:
        path = require(folder / f"fold{fold.index}.json", "python -m stages.infer")
        try:
            raw = json.loads(path.read_text())
            out[fold.index] = {k: (detections_from_dict(v), float(v["seconds"])) for k, v in raw.items()}
        except (ValueError, KeyError, TypeError) as exc:
            raise DataError(f"{path}: unreadable detections ({type(exc).__name__}: {exc})") from None
    return out
