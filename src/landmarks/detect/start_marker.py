"""The pooled folder's marker for ``train.start: imagenet``: no pooled model. Apart from ``pooled`` so that the
pretrain stage's default path (a marker, on every `dvc repro`) imports no torch."""

from __future__ import annotations

from pathlib import Path

from landmarks.artifacts.atomic import atomic_dir, write_json_atomic

IMAGENET_MARKER = "imagenet start: no pooled model"


def write_marker(folder: Path, metrics_name: str) -> None:
    """``train.start: imagenet``: the pooled folder holds only a marker (the same bytes every time: DVC's hash of
    the folder, and so the train stage, stay unchanged)."""
    with atomic_dir(folder) as out:
        write_json_atomic(out / metrics_name, {"start": "imagenet", "note": IMAGENET_MARKER})
