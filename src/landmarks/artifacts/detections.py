"""The infer stage's detections: one JSON per fold, image id -> detections, checked against the rectified images."""

from __future__ import annotations

import json
import math
from pathlib import Path

from landmarks.artifacts.errors import ArtifactError, require
from landmarks.artifacts.rectified import Rectified, read_provenance
from landmarks.artifacts.timings import read_timing
from landmarks.data.records import DataError
from landmarks.types.detections import Detections
from landmarks.types.rle import detections_from_dict

# Beside the detections of a method, where the images have ground-truth labels: the scores against the world's
# static instances (landmarks.detect.infer_folds.against_world_labels).
WORLD_LABELS_JSON = "world_labels.json"


def infer_command(folder: Path, rect: Rectified) -> str:
    """The infer stage's command that writes the detections folder ``folder`` (``Layout.detections_of``:
    ``<seeds>/<seed>/<detections>/<method>``): its method, its seed, ``rect``'s dataset."""
    folder = Path(folder)
    seed = folder.parents[1].name if len(folder.parents) > 1 else ""
    return rect.command("stages.infer", f"+method={folder.name}", *([f"seed={seed}"] if seed.isdigit() else []))


def load_detections(folder: Path, rect: Rectified, timing: Path | None = None
                    ) -> dict[str, dict[str, tuple[Detections, float]]]:
    """fold index -> image id -> (Detections, seconds of inference) for every evaluation image.

    The seconds come from the infer stage's ``timing`` file (``Layout.detections_timing``); where it is not given
    they are NaN. Given but missing, or without an image's seconds, it is refused in one line (the align stage's
    per-pair seconds would otherwise hide the network's)."""
    rerun = infer_command(folder, rect)
    if folder.is_dir():
        rect.check_made_from(folder, read_provenance(folder), rerun)
    seconds = None
    if timing is not None:
        seconds = read_timing(require(timing, rerun, dvc=False), rerun)
    out = {}
    for fold in rect.folds:
        path = require(folder / f"fold{fold.index}.json", rerun, dvc=False)
        try:
            raw = json.loads(path.read_text())
            out[fold.index] = {k: (detections_from_dict(v), math.nan) for k, v in raw.items()}
        except (ValueError, KeyError, TypeError) as exc:
            raise DataError(f"{path}: unreadable detections ({type(exc).__name__}: {exc}); re-run `{rerun}`") from None
        check_matches_images(path, out[fold.index], fold, rect, rerun)
        if seconds is not None:
            fold_seconds = seconds.get(str(fold.index), {})
            missing = sorted(set(out[fold.index]) - set(fold_seconds))
            if missing:
                raise ArtifactError(f"{timing}: no seconds for {len(missing)} images of {path} (e.g. {missing[0]}); "
                                    f"re-run `{rerun}`")
            out[fold.index] = {k: (d, float(fold_seconds[k])) for k, (d, _) in out[fold.index].items()}
    return out


def check_matches_images(path: Path, detections: dict, fold, rect: Rectified, rerun: str | None = None) -> None:
    """Detections must cover every evaluation image of the fold, at the evaluation size (DataError otherwise)."""
    missing = sorted(set(rect.fold_eval_image_ids(fold)) - set(detections))
    if missing:
        raise DataError(f"{path}: no detections for {len(missing)} evaluation images (e.g. {missing[0]}); "
                        f"re-run `{rerun or infer_command(Path(path).parent, rect)}`")
    expected = rect.eval_shape
    for image_id, (dets, _) in detections.items():
        if tuple(dets.image_shape) != expected:
            raise DataError(f"{path}: detections of {image_id} are for a {dets.image_shape[1]}x{dets.image_shape[0]} "
                            f"image, the evaluation images are {expected[1]}x{expected[0]}; re-run "
                            f"`{rerun or infer_command(Path(path).parent, rect)}`")
