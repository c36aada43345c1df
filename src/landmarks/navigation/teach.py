"""The teach run: drive the path once, record the velocity commands and a map image every ``map_spacing_m``.

The teacher drives the path exactly at ``speed_mps``, so its commands as a function of travelled distance are
``v = speed`` and ``omega = speed * curvature(s)``; the repeat replays them by its own odometric distance, as
BearNav does. Map image i is taken at arc length ``i * map_spacing_m`` at time ``start_time + s / speed``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from landmarks.navigation.path import TaughtPath

# render(pose (x, y, heading), unix_time, frame_key) -> image the sensors see (the stage renders and downsamples)
RenderFn = Callable[[tuple[float, float, float], float, int], np.ndarray]


@dataclass(frozen=True)
class MapFrame:
    """One map image: its index, arc length on the path, pose (x, y, heading), UNIX time and image (None when
    no sensor needs images)."""

    index: int
    s: float
    pose: tuple[float, float, float]
    time: float
    image: np.ndarray | None


@dataclass(frozen=True)
class Teach:
    """What the teach run leaves the repeat: the path, its commands (through ``commands``) and the map."""

    path: TaughtPath
    speed_mps: float
    map_spacing_m: float
    start_time: float
    maps: tuple[MapFrame, ...]

    def commands(self, s_odo: float) -> tuple[float, float]:
        """The taught (v m/s, omega rad/s) at odometric distance ``s_odo`` (laps wrap on a closed path)."""
        return self.speed_mps, float(self.speed_mps * self.path.curvature_at(s_odo))

    def map_index(self, s_odo: float, offset: int = 0) -> int:
        """Index of the map image nearest to ``s_odo``, moved by ``offset`` images (wrapping on a closed path,
        clipped to the first/last image on an open one)."""
        i = int(np.floor(float(self.path.wrap_s(s_odo)) / self.map_spacing_m + 0.5)) + offset
        n = len(self.maps)
        return i % n if self.path.closed else min(max(i, 0), n - 1)


def teach(path: TaughtPath, speed_mps: float = 1.0, map_spacing_m: float = 1.0, start_time: float = 0.0,
          render: RenderFn | None = None) -> Teach:
    """Drive ``path`` once at ``speed_mps`` starting at UNIX ``start_time``; ``render`` (None: no images) takes
    each map image. A closed path's map stops short of the seam, which its first image covers."""
    if speed_mps <= 0 or map_spacing_m <= 0:
        raise ValueError("speed_mps and map_spacing_m must be positive")
    # Closed: images 0 .. n-1 with n * spacing <= length, so the last one is at least a spacing before the seam.
    n = int(np.floor(path.length / map_spacing_m + 1e-9)) + (0 if path.closed else 1)
    maps = []
    for i in range(n):
        s = i * map_spacing_m
        x, y, h = (float(v) for v in path.pose(s))
        t = start_time + s / speed_mps
        maps.append(MapFrame(i, s, (x, y, h), t, None if render is None else render((x, y, h), t, i)))
    return Teach(path, float(speed_mps), float(map_spacing_m), float(start_time), tuple(maps))
