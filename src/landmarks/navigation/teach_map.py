"""The teach-time map: map images and their detections, each detected once (the one cache of map detections, for
the realtime benchmarks and the navigation sensors alike)."""

from __future__ import annotations

import time
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from landmarks.align.base import Aligner, Alignment
from landmarks.types.detections import Detections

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
    """The map images of a taught path with their detections, computed once per map image.

    images: map key -> H x W x 3 uint8 RGB at the evaluation resolution.
    detections: map key -> the detector's (filtered) detections of that image: all of them at once when the map is
        recorded (:meth:`record`), or each on its first use when the map holds a ``detector`` (a robot that skips
        part of its map never pays for it).
    detector: computes the detections a map image lacks; None: only the recorded ones.
    """

    images: Mapping[Hashable, np.ndarray]
    detections: dict[Hashable, Detections] = field(default_factory=dict)
    detector: Detector | None = None

    @classmethod
    def record(cls, images: Mapping[Hashable, np.ndarray], detector: Detector) -> "TeachMap":
        keys = list(images)
        found = detector([images[k] for k in keys]) if keys else []
        return cls(dict(images), dict(zip(keys, found)))

    def use_images(self, images: Mapping[Hashable, np.ndarray]) -> None:
        """Map these images from now on. Detections are kept for every key whose image is the same array, so
        sensors sharing this map (a landmark aligner and the fused one on it) detect each map image once."""
        self.detections = {k: d for k, d in self.detections.items() if k in images and images[k] is self.images.get(k)}
        self.images = dict(images)

    def map_detections(self, key: Hashable) -> Detections | None:
        """The detections of map image ``key``, detected now if this is its first use (None without a detector)."""
        if key not in self.detections and self.detector is not None:
            self.detections[key] = self.detector([self.images[key]])[0]
        return self.detections.get(key)

    def align(self, key: Hashable, query: np.ndarray, detector: Detector | None, aligner: Aligner,
              query_det: Detections | None = None) -> tuple[Alignment, FrameTiming]:
        """Align a new camera frame with map image ``key``: detect in the frame (unless ``query_det`` is given
        or the aligner uses no detections), then match. Returns the alignment and where the time went; a map
        image's own first detection is teach-time work, outside both."""
        uses_detections = bool(getattr(aligner, "uses_detections", False))
        map_det = self.map_detections(key) if uses_detections else self.detections.get(key)
        start = time.perf_counter()
        if uses_detections and query_det is None:
            if detector is None:
                raise ValueError("TeachMap.align: this aligner needs detections but no detector was given")
            query_det = detector([query])[0]
        detected = time.perf_counter()
        result = aligner(self.images[key], query, map_det, query_det)
        return result, FrameTiming(detected - start, time.perf_counter() - detected)
