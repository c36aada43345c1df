"""What the report reads from the results layout besides scores and alignments: the mask, training and detection
stages' metrics and galleries, and a method's detections for the failure viewer."""

from __future__ import annotations

import functools
import json
from pathlib import Path

from landmarks.artifacts import Layout
from landmarks.artifacts.detections import WORLD_LABELS_JSON, load_detections
from landmarks.artifacts.rectified import Rectified
from landmarks.artifacts.timings import read_timing
from landmarks.evaluate.mask_sections import MethodArtifacts
from landmarks.evaluate.viewer_sections import DetectionsOf


def _json_or_none(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.is_file() else None


def _png_or_none(path: Path, root: Path) -> tuple[str, bytes] | None:
    return (str(path.relative_to(root)), path.read_bytes()) if path.is_file() else None


def read_method_artifacts(layout: Layout, methods: list[str]) -> list[MethodArtifacts]:
    """Per mask method: the masks folder's and the models folder's metrics (``layout.names["metrics"]``), the two
    stages' timing files, the masks' and detections' galleries and the detections' scores against the world's labels,
    each None where the stage has not run (models and detections of ``layout``'s seed)."""
    metrics = layout.names["metrics"]
    out = []
    for method in methods:
        masks = layout.masks_of(method)
        out.append(MethodArtifacts(
            method=method,
            masks=_json_or_none(masks / metrics),
            training=_json_or_none(layout.model_of(method) / metrics),
            masks_timing=read_timing(layout.masks_timing(method)),
            training_timing=read_timing(layout.training_timing(method)),
            mask_gallery=_png_or_none(masks / layout.names["gallery"], layout.root),
            detection_gallery=_png_or_none(layout.detections_of(method) / layout.names["gallery"], layout.root),
            world_labels=_json_or_none(layout.detections_of(method) / WORLD_LABELS_JSON),
        ))
    return out


def detections_reader(layout: Layout, rect: Rectified) -> DetectionsOf:
    """``method -> its detections`` for ``layout``'s seed (None for the baseline's method and for a method not
    inferred), each read once."""

    @functools.cache
    def detections_of(method: str):
        folder = layout.detections_of(method)
        if method == layout.baseline_method or not folder.is_dir():
            return None
        return load_detections(folder, rect)

    return detections_of
