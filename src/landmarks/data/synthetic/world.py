"""The procedural world: a route, static structures along it, dynamic-object slots, a skyline and textures.

``make_world`` builds everything that does not change with time once; ``World.shapes_at(time)`` adds what does
(cars, people). Rendering is in ``render``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from landmarks.data.synthetic.dynamic import DynamicSlots, dynamic_shapes, layout_dynamic
from landmarks.data.synthetic.layout import GroundGrid, layout_static
from landmarks.data.synthetic.lighting import Lighting, lighting_at
from landmarks.data.synthetic.route import Route, make_route
from landmarks.data.synthetic.shapes import Shapes
from landmarks.data.synthetic.texture import lattice_table, noise_tile

SKYLINE_BINS = 4096  # bearing resolution of the distant skyline (0.09 deg, finer than a pixel at 70 deg / 640)


@dataclass(frozen=True, eq=False)
class Skyline:
    """A distant city silhouette at infinity, as a function of world bearing (so it has no parallax).

    top: (SKYLINE_BINS,) elevation (radians) of the silhouette per bearing bin over [0, 2 pi);
    block: (SKYLINE_BINS,) the id of the distant building each bin belongs to (for its colour and windows).
    """

    top: np.ndarray
    block: np.ndarray

    def bin_of(self, bearing: np.ndarray) -> np.ndarray:
        return (np.mod(bearing, 2 * np.pi) * (SKYLINE_BINS / (2 * np.pi))).astype(np.int64) % SKYLINE_BINS


@dataclass(frozen=True, eq=False)
class World:
    """Everything needed to render the scene at any pose and time. Build with ``make_world``.

    seed: the world's seed (all hashes are keyed by it). route: the taught path. static: static shapes.
    lamps: (L, 3) street-lamp positions. slots: parked-car and walker schedules. skyline: the distant city.
    ground: distance and arc length to the route, per cell, for the ground. tile: periodic noise (N, N, 4) uint8.
    cells: random table for per-cell randomness (bricks, tiles, windows); see texture.lattice.
    utc_offset_h, latitude_deg: where the world is on Earth, for the sun.
    """

    seed: int
    route: Route
    static: Shapes
    lamps: np.ndarray
    slots: DynamicSlots
    skyline: Skyline
    ground: GroundGrid
    tile: np.ndarray
    cells: np.ndarray
    utc_offset_h: float = 0.0
    latitude_deg: float = 50.0

    def lighting_at(self, time: float) -> Lighting:
        return lighting_at(time, self.seed, self.utc_offset_h, self.latitude_deg)

    def shapes_at(self, time: float, daylight: float | None = None) -> Shapes:
        """Static plus dynamic shapes at UNIX ``time``; ``daylight`` (from ``lighting_at``) sets how many walk."""
        if daylight is None:
            daylight = self.lighting_at(time).daylight
        dynamic = dynamic_shapes(self.seed, self.route, self.slots, time, daylight)
        return Shapes.concat([self.static, dynamic])


def make_world(seed: int = 0, route: Route | None = None, length_m: float = 100.0, closed: bool = False,
               utc_offset_h: float = 0.0, latitude_deg: float = 50.0) -> World:
    """A world along ``route`` (default: ``make_route(seed, length_m, closed)``), deterministic for ``seed``.

    Takes a fraction of a second; the result is immutable in use and can be rendered from any process.
    """
    if route is None:
        route = make_route(seed, length_m, closed)
    rng = np.random.default_rng([seed, 0x3D])
    ground = GroundGrid.around(route)
    static, lamps = layout_static(route, ground, rng)
    slots = layout_dynamic(route, ground, rng)
    ground.occupied = np.zeros((0, 0), bool)  # only needed while placing; don't carry it around
    return World(seed=seed, route=route, static=static, lamps=lamps, slots=slots, skyline=_skyline(rng),
                 ground=ground, tile=noise_tile(rng), cells=lattice_table(rng), utc_offset_h=utc_offset_h,
                 latitude_deg=latitude_deg)


def _skyline(rng: np.random.Generator) -> Skyline:
    """Blocks 0.6-4 degrees wide and 0.4-3.5 degrees high, with occasional towers and gaps."""
    top = np.zeros(SKYLINE_BINS)
    block = np.zeros(SKYLINE_BINS, np.int64)
    per_deg = SKYLINE_BINS / 360.0
    i, k = 0, 0
    while i < SKYLINE_BINS:
        width = max(1, int(rng.uniform(0.6, 4.0) * per_deg))
        kind = rng.random()
        elev = rng.uniform(4.0, 8.0) if kind < 0.08 else 0.15 if kind < 0.18 else rng.uniform(0.4, 3.5)
        top[i:i + width] = np.radians(elev)
        block[i:i + width] = k
        i, k = i + width, k + 1
    return Skyline(top=top, block=block)
