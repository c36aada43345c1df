"""The procedural world: a route, static structures along it, dynamic-object slots, a skyline and textures.

``make_world`` builds everything that does not change with time once; ``World.shapes_at(time)`` adds what does
(cars, people, and the periodic objects: staff cars, the service van, wheelie bins; see ``dynamic``). Rendering is in ``render``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from landmarks.data.synthetic.dynamic import DynamicSlots, dynamic_shapes, layout_dynamic, layout_periodic
from landmarks.data.synthetic.layout import GroundGrid, layout_static
from landmarks.data.synthetic.lighting import Lighting, lighting_at
from landmarks.data.synthetic.route import Route, make_route
from landmarks.data.synthetic.shapes import Shapes
from landmarks.data.synthetic.texture import lattice_table, noise_tile

SHADOW_CELL_M = 0.4  # resolution of the occluder raster and the sun's shadow on the ground
SHADOW_REACH_M = 40.0  # occluders farther than this along the sun's ray cast no shadow (long low-sun shadows end)
SHADOW_KEY_S = 900.0  # the shadow is recomputed when the time moves to another quarter hour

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
    occluders: (2, rows, cols) float32 top and bottom height of the static structures over the ground, on a
    ``SHADOW_CELL_M`` raster with the ground grid's origin (for the sun's shadows; see ``sun_shadow``).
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
    occluders: np.ndarray | None = None
    _shadows: dict = field(default_factory=dict, repr=False, compare=False)

    def sun_shadow(self, time: float, sun_dir: np.ndarray) -> np.ndarray | None:
        """The static structures' shadow on the ground at ``time``: (rows, cols) float32 on the occluder raster,
        1 in full shadow, 0 in sun (soft edges); None when the sun is down or there are no occluders.

        Cached per quarter hour (the sun moves about 4 degrees in that time), so a traversal computes it once.
        """
        if self.occluders is None or sun_dir[2] <= 0.01:
            return None
        key = int(np.floor(time / SHADOW_KEY_S))
        if key not in self._shadows:
            if len(self._shadows) > 8:
                self._shadows.clear()
            self._shadows[key] = _cast_shadow(self.occluders, sun_dir)
        return self._shadows[key]

    def lighting_at(self, time: float) -> Lighting:
        return lighting_at(time, self.seed, self.utc_offset_h, self.latitude_deg)

    def shapes_at(self, time: float, daylight: float | None = None) -> Shapes:
        """Static plus dynamic shapes at UNIX ``time``; ``daylight`` (from ``lighting_at``) sets how many walk."""
        if daylight is None:
            daylight = self.lighting_at(time).daylight
        dynamic = dynamic_shapes(self.seed, self.route, self.slots, time, daylight, self.utc_offset_h)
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
    slots = layout_periodic(slots, route, ground, np.random.default_rng([seed, 0x9E71]))  # its own stream
    ground.occupied = np.zeros((0, 0), bool)  # only needed while placing; don't carry it around
    return World(seed=seed, route=route, static=static, lamps=lamps, slots=slots, skyline=_skyline(rng),
                 ground=ground, tile=noise_tile(rng), cells=lattice_table(rng), utc_offset_h=utc_offset_h,
                 latitude_deg=latitude_deg, occluders=_occluders(static, ground))


def _occluders(static: Shapes, ground: GroundGrid) -> np.ndarray:
    """Top and bottom heights of the static primitives rasterised at SHADOW_CELL_M (lower ones drawn first, so
    a cell keeps its highest occluder)."""
    shape = tuple(int(np.ceil(n * ground.cell / SHADOW_CELL_M)) for n in ground.fields.shape[:2])
    top, bottom = np.zeros(shape, np.float32), np.zeros(shape, np.float32)
    walls, cylinders, ellipsoids = static.groups()
    inv = 16.0 / SHADOW_CELL_M  # 4 fractional bits
    ox, oy = (float(v) for v in ground.origin)
    items = []
    for g in walls.geom:
        items.append((g[5], g[4], "line", ((g[0] - ox) * inv, (g[1] - oy) * inv, (g[2] - ox) * inv, (g[3] - oy) * inv)))
    for g in cylinders.geom:
        items.append((g[4], g[3], "disc", ((g[0] - ox) * inv, (g[1] - oy) * inv, g[2] * inv)))
    for g in ellipsoids.geom:
        items.append((g[2] + g[4], g[2] - g[4], "disc", ((g[0] - ox) * inv, (g[1] - oy) * inv, g[3] * inv)))
    for z1, z0, kind, geo in sorted(items, key=lambda it: it[0]):
        for img, value in ((top, float(z1)), (bottom, float(z0))):
            if kind == "line":
                cv2.line(img, (int(geo[0]), int(geo[1])), (int(geo[2]), int(geo[3])), value, 2, cv2.LINE_8, 4)
            else:
                cv2.circle(img, (int(geo[0]), int(geo[1])), max(16, int(geo[2])), value, -1, cv2.LINE_8, 4)
    return np.stack([top, bottom])


def _cast_shadow(occluders: np.ndarray, sun_dir: np.ndarray) -> np.ndarray:
    """March from every ground cell towards the sun: shadowed where an occluder spans the sun ray's height."""
    top, bottom = occluders
    rows, cols = top.shape
    horiz = float(np.hypot(sun_dir[0], sun_dir[1]))
    tan_elev = float(sun_dir[2]) / max(horiz, 1e-6)
    ux, uy = float(sun_dir[0]) / max(horiz, 1e-6), float(sun_dir[1]) / max(horiz, 1e-6)
    reach = min(SHADOW_REACH_M, float(top.max()) / max(tan_elev, 1e-6))
    shadow = np.zeros((rows, cols), bool)
    d, seen = SHADOW_CELL_M, set()
    while d <= reach:
        dj, di = int(round(d * ux / SHADOW_CELL_M)), int(round(d * uy / SHADOW_CELL_M))
        if (di, dj) not in seen and abs(di) < rows and abs(dj) < cols:
            seen.add((di, dj))
            h = np.float32(d * tan_elev)
            # cell (i, j) looks at occluder cell (i + di, j + dj)
            src = (slice(max(di, 0), rows + min(di, 0)), slice(max(dj, 0), cols + min(dj, 0)))
            dst = (slice(max(-di, 0), rows + min(-di, 0)), slice(max(-dj, 0), cols + min(-dj, 0)))
            shadow[dst] |= (top[src] > h) & (bottom[src] < h)
        d += SHADOW_CELL_M if d < 16.0 else 2 * SHADOW_CELL_M
    return cv2.GaussianBlur(shadow.astype(np.float32), (0, 0), 0.8)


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
