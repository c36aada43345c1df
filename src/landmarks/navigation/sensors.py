"""Sensors: what turns the robot's current view into a horizontal shift against a map image.

Every sensor has the same small interface:

    sensor.needs_images                      -> bool (False: the repeat renders nothing for it)
    sensor.teach(maps)                       once, with the teach run's ``MapFrame``s
    sensor.measure(map_index, frame)         -> Measurement(shift_px, ok, seconds, score)

``shift_px`` follows the project's sign, ``x(current) - x(map)``: positive when the scene appears further right
in the current view than in the map image, i.e. the robot is turned left of the map's heading. ``seconds`` is
the compute time the robot would spend (it becomes the correction's latency); ``score`` ranks map images when
the repeat searches neighbours for the along-path correction (higher: better match).

Implementations: ``PerfectSensor`` (exact shift from poses: tests and the upper bound), ``NoCorrection``
(odometry only), ``AlignerSensor`` (any of the project's aligners, with a live detector for landmark aligners).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from landmarks.navigation.path import wrap_angle
from landmarks.navigation.route_map import Detector, RouteMap
from landmarks.navigation.teach import MapFrame


@dataclass(frozen=True)
class Frame:
    """The robot's current view: true pose (x, y, heading), UNIX time, and the image (None for sensors that
    need none)."""

    pose: tuple[float, float, float]
    time: float
    image: np.ndarray | None = None


@dataclass(frozen=True)
class Measurement:
    """One comparison of the current view with one map image (``ok`` False: no usable shift; then 0.0)."""

    shift_px: float
    ok: bool
    seconds: float = 0.0
    score: float = 0.0


class Sensor(Protocol):
    name: str
    needs_images: bool

    def teach(self, maps: Sequence[MapFrame]) -> None: ...

    def measure(self, map_index: int, frame: Frame) -> Measurement: ...


class NoCorrection:
    """Odometry only: never has a shift, so the robot dead-reckons."""

    needs_images = False

    def __init__(self, name: str = "none") -> None:
        self.name = name

    def teach(self, maps: Sequence[MapFrame]) -> None:
        pass

    def measure(self, map_index: int, frame: Frame) -> Measurement:
        return Measurement(0.0, False)


class PerfectSensor:
    """The exact shift of a landmark ``depth_m`` straight ahead of the map image's pose, from the two poses.

    ``depth_m = inf``: the heading-only ground truth of the dataset, ``wrap(h_now - h_map) * px_per_rad``; a
    heading-only sensor cannot see a lateral offset, so it keeps the robot parallel to the path but never brings
    it back. A finite depth adds the parallax a real aligner sees (a robot left of the path sees the scene ahead
    shifted right, and steers back), which is what makes BearNav converge.
    score: minus the along-path distance between the robot and the map image (the nearest image scores best).
    """

    needs_images = False

    def __init__(self, px_per_rad: float, depth_m: float = math.inf, name: str = "perfect") -> None:
        if not depth_m > 0:
            raise ValueError(f"depth_m must be positive, got {depth_m}")
        self.px_per_rad, self.depth_m, self.name = float(px_per_rad), float(depth_m), name
        self._poses: list[tuple[float, float, float]] = []

    def teach(self, maps: Sequence[MapFrame]) -> None:
        self._poses = [m.pose for m in maps]

    def measure(self, map_index: int, frame: Frame) -> Measurement:
        mx, my, mh = self._poses[map_index]
        x, y, h = frame.pose
        if math.isinf(self.depth_m):
            bearing = mh
        else:
            bearing = math.atan2(my + self.depth_m * math.sin(mh) - y, mx + self.depth_m * math.cos(mh) - x)
        along = (x - mx) * math.cos(mh) + (y - my) * math.sin(mh)
        return Measurement(float(wrap_angle(h - bearing)) * self.px_per_rad, True, 0.0, -abs(along))


class AlignerSensor:
    """Any aligner of the project (``aligner(map_img, query_img, map_det, query_det) -> Alignment``).

    detector: ``images -> [Detections]`` for aligners with ``uses_detections`` (landmark aligners, fused); None
        for the SIFT baseline. Map detections live in a ``RouteMap``, computed once per map image (on its first
        use, outside the measured time, as at teach time); the current view's detections are computed live and
        belong to ``seconds``. Comparing one view with several map images (the along-path search) detects it only
        once, so the seconds of those measurements add up to the robot's real cost.
    teach_map: a ``RouteMap`` holding the same detector, shared between sensors that see the same map (e.g. a
        landmark aligner and the fused aligner built on it) so each map image is detected once; None: a private one.
    """

    needs_images = True

    def __init__(self, aligner: Callable, detector: Detector | None = None, name: str = "aligner",
                 teach_map: RouteMap | None = None) -> None:
        self.aligner, self.detector, self.name = aligner, detector, name
        self.uses_detections = bool(getattr(aligner, "uses_detections", False))
        if self.uses_detections and detector is None:
            raise ValueError(f"{name}: the aligner uses detections, so the sensor needs a detector")
        self.map = RouteMap({}, detector=detector) if teach_map is None else teach_map
        self._last: tuple[Frame | None, object] = (None, None)

    def teach(self, maps: Sequence[MapFrame]) -> None:
        if any(m.image is None for m in maps):
            raise ValueError(f"{self.name}: map frames carry no images; teach with a render function")
        self.map.use_images({m.index: m.image for m in maps})
        self._last = (None, None)

    def measure(self, map_index: int, frame: Frame) -> Measurement:
        if frame.image is None:
            raise ValueError(f"{self.name}: the current frame carries no image")
        if self.uses_detections:
            self.map.map_detections(map_index)  # teach-time work: before the clock starts
        t0 = time.perf_counter()
        result, _ = self.map.align(map_index, frame.image, self.detector, self.aligner, self._query_detections(frame))
        seconds = time.perf_counter() - t0
        return Measurement(float(result.shift_px), bool(result.ok), seconds, float(result.votes))

    def _query_detections(self, frame: Frame):
        if not self.uses_detections:
            return None
        if self._last[0] is not frame:
            self._last = (frame, self.detector([frame.image])[0])
        return self._last[1]
