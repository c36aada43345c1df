"""Map images and their detections, computed once at teach time."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np

from landmarks.align.base import Aligner, Alignment
from landmarks.detect.detections import Detections

Detector = Callable[[Sequence[np.ndarray]], list[Detections]]


@dataclass
class FrameTiming:
    """Seconds spent on one frame: the network on the query image, and the matching."""

    detect_s: float
    match_s: float

    @property
    def total_s(self) -> float:
        return self.detect_s + self.match_s


@dataclass
class TeachMap:
    """The map images of a taught path with their detections (computed once, when the map is recorded).

    images: map key -> H x W x 3 uint8 RGB at the evaluation resolution.
    detections: map key -> the detector's (filtered) detections of that image.
    """

    images: Mapping[str, np.ndarray]
    detections: Mapping[str, Detections] = field(default_factory=dict)

    @classmethod
    def record(cls, images: Mapping[str, np.ndarray], detector: Detector) -> "TeachMap":
        keys = list(images)
        found = detector([images[k] for k in keys]) if keys else []
        return cls(dict(images), dict(zip(keys, found)))

    def align(self, key: str, query: np.ndarray, detector: Detector | None, aligner: Aligner,
              query_det: Detections | None = None) -> tuple[Alignment, FrameTiming]:
        """Align a new camera frame with map image ``key``: detect in the frame (unless ``query_det`` is given
        or the aligner uses no detections), then match. Returns the alignment and where the time went."""
        start = time.perf_counter()
        if aligner.uses_detections and query_det is None:
            if detector is None:
                raise ValueError("TeachMap.align: this aligner needs detections but no detector was given")
            query_det = detector([query])[0]
        detected = time.perf_counter()
        result = aligner(self.images[key], query, self.detections.get(key), query_det)
        return result, FrameTiming(detected - start, time.perf_counter() - detected)
