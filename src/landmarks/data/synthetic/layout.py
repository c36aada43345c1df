"""Where things stand: a ground grid (distance to the route, occupancy) and the static structures along the route.

Cross-section of the street, by distance from the taught path (both sides):

    0 - 3.5 m   road (the robot drives on its centre line); parked cars at ~2.35 m (see ``dynamic``)
    3.5 - 3.7   kerb; lamp posts, sign poles, bins and bollards at 3.7 - 4.1 m; people walk at 4.4 - 5.0 m
    5.9 - 7     hedges
    5.6 - 9     trees
    6.5 - 30    building fronts (varied setbacks, so there is parallax between them)

Every structure's footprint is checked against the distance-to-route raster (never on the path) and against the
occupancy raster (no two structures overlap).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from landmarks.data.synthetic.route import Route
from landmarks.data.synthetic.shapes import (BRICK, CROWN, HEDGE, LAMP, PANEL, PLASTER, POLE, SIGN, TRUNK, WALL,
                                             ShapeBuilder, Shapes, box_corners, box_edges)

FIRST_STRUCTURE_LABEL = 3  # 2 is the distant skyline
MAX_STATIC_LABEL = 999
FAR_M = 14.0  # distances beyond this are stored as FAR_M: nothing looks further than that

_PALETTE = {
    BRICK: [(0.46, 0.20, 0.12), (0.52, 0.29, 0.18), (0.36, 0.17, 0.11), (0.62, 0.50, 0.34), (0.42, 0.26, 0.20)],
    PLASTER: [(0.78, 0.72, 0.60), (0.60, 0.66, 0.72), (0.74, 0.56, 0.44), (0.56, 0.62, 0.50), (0.82, 0.81, 0.78),
              (0.80, 0.70, 0.40)],
    PANEL: [(0.52, 0.52, 0.50), (0.44, 0.46, 0.50), (0.60, 0.58, 0.54)],
}
_FRAMES = [(0.85, 0.85, 0.82), (0.12, 0.12, 0.13), (0.35, 0.22, 0.14), (0.25, 0.32, 0.28)]


@dataclass
class GroundGrid:
    """A raster over the world: ``fields`` (rows, cols, 2) float32 with, per cell, the distance to the route
    (metres, capped at FAR_M) and the arc length of the nearest route point; and ``occupied`` (bool).

    Cell (row i, col j) covers x in origin_x + cell * [j, j+1), y in origin_y + cell * [i, i+1).
    """

    origin: np.ndarray
    cell: float
    fields: np.ndarray
    occupied: np.ndarray

    @property
    def dist(self) -> np.ndarray:
        return self.fields[:, :, 0]

    @staticmethod
    def around(route: Route, margin_m: float = 50.0, cell: float = 0.2) -> "GroundGrid":
        """A grid covering the route plus ``margin_m``; exact distances within FAR_M of the route."""
        s = np.arange(0.0, route.length + cell, cell)
        pts = route.position(np.clip(s, 0.0, route.length))
        origin = pts.min(axis=0) - margin_m
        shape = tuple(np.ceil((pts.max(axis=0) + margin_m - origin) / cell).astype(int)[::-1])
        # Rasterise a band around the route, then measure exact distances only inside it (cheap and precise).
        band = np.zeros(shape, np.uint8)
        line = np.round((pts - origin) / cell * 16).astype(np.int32)  # 4 fractional bits
        cv2.polylines(band, [line], route.closed, 1, thickness=int(2 * FAR_M / cell) + 3, shift=4)
        fields = np.zeros((*shape, 2), np.float32)
        fields[:, :, 0] = FAR_M
        rows, cols = np.nonzero(band)
        dist, along = route.nearest(origin + cell * (np.stack([cols, rows], axis=1) + 0.5))
        fields[rows, cols, 0] = np.minimum(dist, FAR_M)
        fields[rows, cols, 1] = along
        return GroundGrid(origin, cell, fields, np.zeros(shape, bool))

    def polygon(self, corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cells (rows, cols) covered by a convex polygon (metres)."""
        draw = lambda m, px: cv2.fillConvexPoly(m, px(corners), 1, shift=4)  # noqa: E731
        return self._footprint(np.asarray(corners), 0.0, draw)

    def disc(self, centre, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """Cells (rows, cols) covered by a disc (metres)."""
        r16 = max(16, int(radius / self.cell * 16))
        return self._footprint(np.asarray(centre)[None], radius,
                               lambda m, px: cv2.circle(m, tuple(int(v) for v in px(centre)), r16, 1, -1, shift=4))

    def reserve(self, cells: tuple[np.ndarray, np.ndarray], clearance_m: float) -> bool:
        """Mark ``cells`` occupied if they are all free and at least ``clearance_m`` from the route."""
        rows, cols = cells
        if len(rows) == 0 or self.dist[rows, cols].min() < clearance_m or self.occupied[rows, cols].any():
            return False
        self.occupied[rows, cols] = True
        return True

    def _footprint(self, points: np.ndarray, radius: float, draw) -> tuple[np.ndarray, np.ndarray]:
        """Cells set by ``draw(mask, to_px)``, drawn into a small window around ``points`` (+ ``radius``);
        ``to_px`` maps metres to that window's pixels with 4 fractional bits (cv2's ``shift=4``)."""
        lo = np.floor((points.min(axis=0) - radius - self.origin) / self.cell).astype(int) - 1
        hi = np.ceil((points.max(axis=0) + radius - self.origin) / self.cell).astype(int) + 2
        lo, hi = np.maximum(lo, 0), np.minimum(hi, self.dist.shape[::-1])
        if np.any(hi <= lo):
            return np.zeros(0, int), np.zeros(0, int)
        mask = np.zeros((hi[1] - lo[1], hi[0] - lo[0]), np.uint8)
        corner = self.origin + lo * self.cell
        draw(mask, lambda p: np.round((np.asarray(p) - corner) / self.cell * 16).astype(np.int32))
        rows, cols = np.nonzero(mask)
        return rows + lo[1], cols + lo[0]


class _Labels:
    """Hands out static instance labels, refusing to run into the dynamic range."""

    def __init__(self) -> None:
        self.next = FIRST_STRUCTURE_LABEL

    def new(self) -> int:
        if self.next > MAX_STATIC_LABEL:
            raise ValueError(f"the world has more than {MAX_STATIC_LABEL - FIRST_STRUCTURE_LABEL + 1} static "
                             f"structures; use a shorter route")
        self.next += 1
        return self.next - 1


def arc_range(route: Route, extend_m: float) -> tuple[float, float]:
    """Arc lengths along which to line the street: past the ends of an open route, once round a closed one."""
    return (0.0, route.length) if route.closed else (-extend_m, route.length + extend_m)


def layout_static(route: Route, grid: GroundGrid, rng: np.random.Generator) -> tuple[Shapes, np.ndarray]:
    """Buildings, lamp posts, sign poles, hedges, bins, bollards and trees along both sides of ``route``,
    reserving ``grid`` cells (in that order: later kinds fill the gaps the earlier ones leave).

    Returns the static shapes and the lamp positions (L, 3) that light the street at night.
    """
    b, labels, lamps = ShapeBuilder(), _Labels(), []
    for side in (1.0, -1.0):
        _buildings(route, grid, rng, b, labels, side)
    for side in (1.0, -1.0):
        _poles(route, grid, rng, b, labels, side, lamps)
    for side in (1.0, -1.0):
        _hedges(route, grid, rng, b, labels, side)
        _furniture(route, grid, rng, b, labels, side)
    for side in (1.0, -1.0):
        _trees(route, grid, rng, b, labels, side)
    return b.build(), np.array(lamps, np.float64).reshape(-1, 3)


def _frame(route: Route, s: float, side: float, lateral: float):
    """The point ``lateral`` metres to ``side`` (+1 left, -1 right) of the route at ``s``; the tangent heading."""
    return route.position(s) + side * lateral * route.left_normal(s), float(route.heading(s))


def _buildings(route, grid, rng, b: ShapeBuilder, labels: _Labels, side: float) -> None:
    s, end = arc_range(route, 25.0)
    s += rng.uniform(0.0, 4.0)
    while s < end:
        if rng.random() < 0.15:  # an open lot, for trees and a view of what lies behind
            s += rng.uniform(5.0, 12.0)
            continue
        width, depth = rng.uniform(7.0, 16.0), rng.uniform(6.0, 12.0)
        front = rng.uniform(6.5, 16.0) if rng.random() < 0.8 else rng.uniform(16.0, 26.0)
        centre, heading = _frame(route, s + width / 2, side, front + depth / 2)
        corners = box_corners(centre, heading, width, depth)
        if grid.reserve(grid.polygon(corners), clearance_m=5.5):
            _building(b, labels.new(), rng, centre, heading, width, depth)
        s += width + rng.uniform(1.0, 5.0)


def _building(b: ShapeBuilder, label: int, rng, centre, heading: float, width: float, depth: float) -> None:
    """A box with a wall style, colour and window grid; each wall lays its window columns out centred."""
    style = int(rng.choice([BRICK, PLASTER, PANEL], p=[0.45, 0.35, 0.2]))
    palette = _PALETTE[style]
    colour = np.array(palette[rng.integers(len(palette))]) * rng.uniform(0.85, 1.1)
    frame = _FRAMES[rng.integers(len(_FRAMES))]
    floor_h = rng.uniform(2.8, 3.4)
    spacing = rng.uniform(1.7, 2.8)
    win_w, win_h, sill = rng.uniform(0.9, min(1.6, spacing - 0.45)), rng.uniform(1.2, 1.8), rng.uniform(0.7, 1.0)
    top = int(rng.integers(2, 7)) * floor_h + rng.uniform(0.3, 0.8)
    for i, (p0, p1) in enumerate(box_edges(centre, heading, width, depth)):
        length = float(np.hypot(*(p1 - p0)))
        n_cols = max(0, int((length - 1.2) // spacing))
        offset = (length - n_cols * spacing) / 2.0
        b.wall(p0, p1, 0.0, top, label, WALL, colour, frame,
               params=(floor_h, spacing, win_w, win_h, sill, n_cols, offset, style), key=label * 8 + i)


def _poles(route, grid, rng, b: ShapeBuilder, labels: _Labels, side: float, lamps: list) -> None:
    """Lamp posts every 9-15 m, a quarter of them replaced by a sign pole with a plate facing the traffic."""
    s, end = arc_range(route, 15.0)
    s += rng.uniform(0.0, 8.0)
    while s < end:
        pos, heading = _frame(route, s, side, rng.uniform(3.7, 4.1))
        if grid.reserve(grid.disc(pos, 0.3), clearance_m=3.4):
            label = labels.new()
            if rng.random() < 0.25:
                _sign(b, label, rng, pos, heading)
            else:
                height = rng.uniform(4.5, 6.0)
                b.cylinder(pos, 0.07, 0.0, height, label, POLE, (0.16, 0.18, 0.17), key=label)
                b.ellipsoid((*pos, height + 0.08), 0.28, 0.16, label, LAMP, (0.85, 0.85, 0.8), key=label)
                lamps.append((*pos, height))
        s += rng.uniform(9.0, 15.0)


def _sign(b: ShapeBuilder, label: int, rng, pos, heading: float) -> None:
    """A thin pole with a square plate whose face looks down the route at the oncoming robot."""
    t = np.array([np.cos(heading), np.sin(heading)])
    n = np.array([-t[1], t[0]])
    face = pos - 0.06 * t
    half = 0.3 * n
    pattern = int(rng.integers(3))
    colours = [(0.75, 0.08, 0.06), (0.05, 0.22, 0.62), (0.85, 0.65, 0.05)]
    b.cylinder(pos, 0.04, 0.0, 2.6, label, POLE, (0.5, 0.5, 0.52), key=label)
    # Front face: p0 -> p1 runs along -n so that its right-hand normal is -t (towards the oncoming robot).
    b.wall(face + half, face - half, 1.95, 2.55, label, SIGN, colours[pattern], (0.92, 0.92, 0.9),
           params=(pattern,), key=label)
    b.wall(face - half + 0.02 * t, face + half + 0.02 * t, 1.95, 2.55, label, POLE, (0.55, 0.55, 0.56), key=label)


def _trees(route, grid, rng, b: ShapeBuilder, labels: _Labels, side: float) -> None:
    """Trees every 4-9 m where there is room: a trunk and a crown of three overlapping ellipsoids."""
    s, end = arc_range(route, 20.0)
    s += rng.uniform(0.0, 6.0)
    while s < end:
        pos, _ = _frame(route, s, side, rng.uniform(5.6, 9.0))
        a = rng.uniform(1.3, 2.6)
        if grid.reserve(grid.disc(pos, 0.6 * a), clearance_m=4.5):
            label = labels.new()
            trunk_h, bv = rng.uniform(1.8, 3.0), a * rng.uniform(0.8, 1.3)
            cz = trunk_h + 0.8 * bv
            leaves = np.array([0.16, 0.30, 0.10]) * rng.uniform(0.7, 1.2, size=3)
            b.cylinder(pos, rng.uniform(0.12, 0.24), 0.0, cz, label, TRUNK, (0.26, 0.19, 0.13), key=label)
            b.ellipsoid((*pos, cz), a, bv, label, CROWN, leaves, key=label)
            for k in range(2):  # lobes break the perfect ellipse outline
                ang = rng.uniform(0, 2 * np.pi)
                off = 0.45 * a * np.array([np.cos(ang), np.sin(ang)])
                b.ellipsoid((*(pos + off), cz + rng.uniform(-0.3, 0.3) * bv), 0.65 * a, 0.65 * bv, label, CROWN,
                            leaves * rng.uniform(0.85, 1.15), key=label * 4 + k + 1)
        s += rng.uniform(4.0, 9.0)


def _hedges(route, grid, rng, b: ShapeBuilder, labels: _Labels, side: float) -> None:
    """Clipped hedges 4-10 m long behind the pavement, where nothing else stands."""
    s, end = arc_range(route, 15.0)
    s += rng.uniform(0.0, 10.0)
    while s < end:
        length, depth, height = rng.uniform(4.0, 10.0), rng.uniform(0.5, 0.9), rng.uniform(0.8, 1.5)
        centre, heading = _frame(route, s + length / 2, side, rng.uniform(5.9, 6.6) + depth / 2)
        if rng.random() < 0.5 and grid.reserve(grid.polygon(box_corners(centre, heading, length, depth)), 5.7):
            leaves = np.array([0.12, 0.26, 0.08]) * rng.uniform(0.75, 1.2, size=3)
            label = labels.new()
            b.box(centre, heading, length, depth, 0.0, height, label, HEDGE, leaves, key=label)
        s += length + rng.uniform(3.0, 12.0)


def _furniture(route, grid, rng, b: ShapeBuilder, labels: _Labels, side: float) -> None:
    """Litter bins and short rows of bollards along the kerb."""
    s, end = arc_range(route, 15.0)
    s += rng.uniform(0.0, 6.0)
    while s < end:
        if rng.random() < 0.5:
            pos, _ = _frame(route, s, side, rng.uniform(3.8, 4.2))
            if grid.reserve(grid.disc(pos, 0.35), clearance_m=3.5):
                colour = [(0.10, 0.25, 0.12), (0.25, 0.25, 0.27), (0.55, 0.35, 0.08)][rng.integers(3)]
                label = labels.new()
                radius, height = rng.uniform(0.25, 0.32), rng.uniform(0.9, 1.1)
                b.cylinder(pos, radius, 0.0, height, label, POLE, colour, key=label)
        else:
            label = None  # one label for the row, taken when its first bollard fits
            for k in range(int(rng.integers(2, 5))):
                pos, _ = _frame(route, s + 1.2 * k, side, 3.75)
                if grid.reserve(grid.disc(pos, 0.12), clearance_m=3.5):
                    label = labels.new() if label is None else label
                    b.cylinder(pos, 0.08, 0.0, 0.9, label, POLE, (0.75, 0.75, 0.72), key=label * 5 + k)
        s += rng.uniform(6.0, 14.0)
