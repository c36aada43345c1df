"""The route's map: map images and their detections, each detected once (the one cache of map detections, for
the realtime benchmarks and the navigation sensors alike), and, for a robot, the taught route itself.

A robot's map (:meth:`RouteMap.teach`) also holds the places (their key, odometry distance along the taught path and
time), one aligner with each place's teach-time side (``align.base.teach``: SIFT's keypoints and descriptors, a
learned backbone's features, the landmark detections) and the detector for the frames. :meth:`RouteMap.repeat`
aligns a new frame with the place nearest its odometry distance, as BearNav does. ``route_map_file`` writes and
reads it as one file (:meth:`save`, :meth:`load`) with no Hydra, DVC or training code.
"""

from __future__ import annotations

import bisect
import time
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from landmarks.align.base import Aligner, Alignment
from landmarks.align.base import repeat as repeat_taught
from landmarks.align.base import teach as teach_side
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


@dataclass(frozen=True)
class Place:
    """One taught place: its key in the map, its odometry distance (m) from the path's start, its UNIX time."""

    key: str
    distance_m: float
    time: float


@dataclass(frozen=True)
class RepeatedFrame:
    """What :meth:`RouteMap.repeat` gives for one frame: the place it was aligned with, the alignment (shift, votes,
    ok) and where the time went (``timing.total_s``: the frame's latency)."""

    place: Place
    alignment: Alignment
    timing: FrameTiming


@dataclass
class RouteMap:
    """The map images of a taught path with their detections, computed once per map image.

    images: map key -> H x W x 3 uint8 RGB at the evaluation resolution.
    detections: map key -> the detector's (filtered) detections of that image: all of them at once when the map is
        recorded (:meth:`record`), or each on its first use when the map holds a ``detector`` (a robot that skips
        part of its map never pays for it).
    detector: computes the detections a map image lacks; None: only the recorded ones.
    places, aligner, taught, info: a robot's route (:meth:`teach`; empty for the benchmarks' cache): the places in
        distance order, the aligner, each place's teach-time side, and what the map file records (the aligner's and
        detector's settings, provenance).
    """

    images: Mapping[Hashable, np.ndarray]
    detections: dict[Hashable, Detections] = field(default_factory=dict)
    detector: Detector | None = None
    places: tuple[Place, ...] = ()
    aligner: Aligner | None = None
    taught: dict[Hashable, object] = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    @classmethod
    def teach(cls, images: Mapping[str, np.ndarray], places: Sequence[Place], aligner: Aligner,
              detector: Detector | None = None, info: Mapping | None = None) -> "RouteMap":
        """A robot's map of one taught traversal: ``images`` by place key (evaluation resolution), the ``places``,
        and the aligner's teach-time side of each, with the map images' detections when the aligner uses them."""
        places = tuple(sorted(places, key=lambda p: p.distance_m))
        if not places:
            raise ValueError("RouteMap.teach: no places")
        keys = [p.key for p in places]
        if len(set(keys)) != len(keys) or set(keys) - set(images):
            raise ValueError("RouteMap.teach: place keys must be unique and each have an image")
        uses_detections = bool(getattr(aligner, "uses_detections", False))
        if uses_detections and detector is None:
            raise ValueError("RouteMap.teach: this aligner needs detections but no detector was given")
        route = cls({k: images[k] for k in keys}, detector=detector if uses_detections else None, places=places,
                    aligner=aligner, info=dict(info or {}))
        for key in keys:
            route.taught[key] = teach_side(aligner, route.images[key], route.map_detections(key))
        return route

    def place_at(self, distance_m: float) -> Place:
        """The taught place nearest ``distance_m`` along the path (the first of two equally near)."""
        distances = [p.distance_m for p in self.places]
        i = bisect.bisect_left(distances, distance_m)
        near = [j for j in (i - 1, i) if 0 <= j < len(self.places)]
        return self.places[min(near, key=lambda j: abs(distances[j] - distance_m))]

    def repeat(self, frame: np.ndarray, distance_m: float) -> RepeatedFrame:
        """Align a camera frame (evaluation resolution, RGB uint8) taken ``distance_m`` along the path with the
        nearest taught place: detect in the frame if the aligner uses detections, then the aligner's per-frame
        side against the place's taught side."""
        if self.aligner is None:
            raise ValueError("RouteMap.repeat: this map holds no route (use RouteMap.teach or RouteMap.load)")
        place = self.place_at(distance_m)
        start = time.perf_counter()
        query_det = self.detector([frame])[0] if self.detector is not None else None
        detected = time.perf_counter()
        alignment = repeat_taught(self.aligner, self.taught[place.key], frame, query_det)
        return RepeatedFrame(place, alignment, FrameTiming(detected - start, time.perf_counter() - detected))

    def save(self, path: str | Path, detector_state: Mapping | None = None,
             files: Mapping[str, Path] | None = None) -> None:
        """Write the route as one file (``route_map_file``); ``detector_state``: the detector's weights; ``files``:
        where the aligner's ``weights`` files are (embedded in the map)."""
        from landmarks.navigation.route_map_file import save_route_map

        save_route_map(self, Path(path), detector_state, files)

    @classmethod
    def load(cls, path: str | Path, expect_settings_hash: str | None = None) -> "RouteMap":
        """Read a route written by :meth:`save`, checking its format version and every hash it records (and, when
        given, that its aligner's settings hash is ``expect_settings_hash``): a mismatch is one ``DataError``."""
        from landmarks.navigation.route_map_file import load_route_map

        return load_route_map(Path(path), expect_settings_hash)

    @classmethod
    def record(cls, images: Mapping[Hashable, np.ndarray], detector: Detector) -> "RouteMap":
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
                raise ValueError("RouteMap.align: this aligner needs detections but no detector was given")
            query_det = detector([query])[0]
        detected = time.perf_counter()
        result = aligner(self.images[key], query, map_det, query_det)
        return result, FrameTiming(detected - start, time.perf_counter() - detected)
