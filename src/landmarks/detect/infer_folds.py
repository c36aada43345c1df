"""Detections of a mask method: each fold's detector on the evaluation images of that fold's pairs.

``detect_method`` writes ``<detections>/<method>/<fold>.json`` (image id -> scores, boxes, RLE masks at the
evaluation resolution), filtered as in the study, the provenance, ``gallery.png``: map | query pairs with their
detections, and where the images have ground-truth labels (the synthetic world) ``world_labels.json``: the
detections scored against the world's static instances, overall and per condition; the seconds the network took on each image go to a file of their own (``Layout.detections_timing``), so
the detections' bytes are the same on every run.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from landmarks.artifacts.atomic import atomic_dir, write_bytes_atomic, write_json_atomic
from landmarks.artifacts.detections import WORLD_LABELS_JSON
from landmarks.artifacts.layout import Layout
from landmarks.artifacts.rectified import PROVENANCE_JSON, Rectified, read_provenance
from landmarks.data.imageio import encode_png
from landmarks.detect.detector import DetectorSpec, load_detector
from landmarks.detect.infer import detect
from landmarks.detect.world_labels import scores_by_condition
from landmarks.masks.quality import MIN_INSTANCE_FRACTION
from landmarks.types.detections import Detections
from landmarks.types.rle import detections_from_dict, detections_to_dict
from landmarks.viz.gallery import label, overlay_masks, tile

GALLERY_PAIRS = 6


@dataclass(frozen=True)
class InferenceSettings:
    """The study's filters (see ``landmarks.detect.infer.detect``) and the arithmetic precision."""

    min_score: float
    max_area_fraction: float
    mask_threshold: float
    precision: str


@dataclass(frozen=True)
class InferenceSummary:
    """What a run found: detections per image and the network's seconds per image, over every image."""

    counts: list[int]
    seconds: list[float]

    def line(self, method: str) -> str:
        return (f"{method}: {np.mean(self.counts):.2f} detections/image over {len(self.counts)} images, "
                f"{1e3 * np.mean(self.seconds):.0f} ms/image")


def detect_method(layout: Layout, rect: Rectified, method: str, detector: DetectorSpec,
                  settings: InferenceSettings) -> InferenceSummary:
    """Detect with every fold's trained detector of ``method`` on that fold's evaluation images, and publish."""
    pairs = {p.pair_id: p for p in rect.pairs}
    models = layout.model_of(method)
    if models.is_dir():
        rect.check_made_from(models, read_provenance(models),
                             f"python -m stages.train +method={method} seed={layout.seed}")
    seconds, counts = [], []
    timing: dict[str, dict[str, float]] = {}
    every: dict[str, Detections] = {}
    with atomic_dir(layout.detections_of(method)) as out:
        gallery_rows = []
        for fold in rect.folds:
            stem = layout.fold(fold.index)
            model = load_detector(detector, models / f"{stem}.pt")
            fold_pairs = [pairs[i] for i in fold.eval_pair_ids]
            found = {}
            for image_id in rect.fold_eval_image_ids(fold):
                image = rect.eval_image(image_id)
                t0 = time.perf_counter()
                (det,) = detect(model, [image], min_score=settings.min_score,
                                max_area_fraction=settings.max_area_fraction, mask_threshold=settings.mask_threshold,
                                precision=settings.precision)
                dt = time.perf_counter() - t0
                seconds.append(dt)
                counts.append(len(det))
                found[image_id] = detections_to_dict(det)
                every[image_id] = det
                timing.setdefault(str(fold.index), {})[image_id] = dt
            write_json_atomic(out / f"{stem}.json", found)
            for p in fold_pairs[:: max(1, len(fold_pairs) // GALLERY_PAIRS)][: GALLERY_PAIRS // len(rect.folds) + 1]:
                gallery_rows.append([overlay(rect, p.map_id, found, "map"), overlay(rect, p.query_id, found, "query")])
        write_bytes_atomic(out / layout.names["gallery"], encode_png(tile(gallery_rows[:GALLERY_PAIRS])))
        if rect.has_labels():
            write_json_atomic(out / WORLD_LABELS_JSON, against_world_labels(rect, every, settings.max_area_fraction))
        write_json_atomic(out / PROVENANCE_JSON, {"rectified": rect.identity})
        rect.check_unchanged()  # a rectify meanwhile: publish nothing
        write_json_atomic(layout.detections_timing(method), timing)  # first: never new detections beside old seconds
    return InferenceSummary(counts, seconds)


def against_world_labels(rect: Rectified, detections: dict[str, Detections], max_area_fraction: float) -> dict:
    """The detections scored against the synthetic world's static instances, overall and per light condition
    (``landmarks.detect.world_labels.scores_by_condition``): what the detectors find of the world, not of their masks."""
    from landmarks.data.synthetic import is_dynamic, is_static  # the synthetic world's label encoding

    scores = scores_by_condition(detections, rect.labels, rect.conditions or {}, rect.eval_shape, is_static,
                                 is_dynamic, MIN_INSTANCE_FRACTION, max_area_fraction)
    return {c: {k: (None if isinstance(v, float) and np.isnan(v) else v) for k, v in r.items()}
            for c, r in scores.items()}


def overlay(rect: Rectified, image_id: str, found: dict, role: str) -> np.ndarray:
    """The evaluation image with its detections drawn, labelled with its role and count."""
    det = detections_from_dict(found[image_id])
    return label(overlay_masks(rect.eval_image(image_id), det.masks), f"{role} {image_id}: {len(det)}")
