"""The taught path: a polyline in the ground plane, open or closed, parameterised by arc length."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

_STEP_M = 0.25  # vertex spacing of generated routes; fine enough that the polyline looks smooth in turns
_DENSE_M = 0.05  # sample spacing for distance queries; the error is at most half of it


@dataclass(frozen=True, eq=False)
class Route:
    """A path through the world.

    points: (N, 2) vertices in metres, in driving order. A closed route joins the last vertex back to the first
    (do not repeat the first vertex). Arc length ``s`` runs from 0 at ``points[0]``; on a closed route it wraps
    modulo ``length``, on an open one positions beyond the ends continue straight along the end segments.
    """

    points: np.ndarray
    closed: bool = False

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
            raise ValueError(f"route points must have shape (N >= 2, 2), got {pts.shape}")
        verts = np.vstack([pts, pts[:1]]) if self.closed else pts
        seg = np.diff(verts, axis=0)
        seg_len = np.hypot(seg[:, 0], seg[:, 1])
        if np.any(seg_len <= 0):
            raise ValueError("route has repeated consecutive vertices")
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "_verts", verts)
        object.__setattr__(self, "_cum", np.concatenate([[0.0], np.cumsum(seg_len)]))

    @property
    def length(self) -> float:
        return float(self._cum[-1])

    def position(self, s) -> np.ndarray:
        """Points at arc lengths ``s`` (array-like), shape (..., 2)."""
        s = np.asarray(s, dtype=np.float64)
        if self.closed:
            s = np.mod(s, self.length)
        i = np.clip(np.searchsorted(self._cum, s, side="right") - 1, 0, len(self._verts) - 2)
        a, b = self._verts[i], self._verts[i + 1]
        frac = (s - self._cum[i]) / (self._cum[i + 1] - self._cum[i])  # < 0 or > 1 extrapolates open ends
        return a + frac[..., None] * (b - a)

    def heading(self, s, half_window_m: float = 0.5) -> np.ndarray:
        """Tangent heading (radians, CCW from +x) at arc lengths ``s``.

        Taken from the chord between ``s - half_window_m`` and ``s + half_window_m`` so that it turns smoothly
        through the polyline's vertices instead of jumping.
        """
        d = self.position(np.asarray(s, dtype=np.float64) + half_window_m) - self.position(
            np.asarray(s, dtype=np.float64) - half_window_m)
        return np.arctan2(d[..., 1], d[..., 0])

    def pose(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, heading) arrays at arc lengths ``s``: the taught camera pose looks along the tangent."""
        p = self.position(s)
        return p[..., 0], p[..., 1], self.heading(s)

    def left_normal(self, s) -> np.ndarray:
        """Unit vectors pointing to the left of the direction of travel at ``s``, shape (..., 2)."""
        h = self.heading(s)
        return np.stack([-np.sin(h), np.cos(h)], axis=-1)

    def distance(self, points) -> np.ndarray:
        """Distance (m) from each point (..., 2) to the route polyline (open routes: between their ends)."""
        return self.nearest(points)[0]

    def nearest(self, points) -> tuple[np.ndarray, np.ndarray]:
        """(distance to the route, arc length of the nearest route point) for each point (..., 2)."""
        pts = np.asarray(points, dtype=np.float64)
        d, i = self._tree().query(pts.reshape(-1, 2))
        return d.reshape(pts.shape[:-1]), (i * _DENSE_M).reshape(pts.shape[:-1])

    def _tree(self) -> cKDTree:
        tree = self.__dict__.get("_kdtree")
        if tree is None:
            s = np.arange(0.0, self.length + 1e-9, _DENSE_M)
            tree = cKDTree(self.position(np.clip(s, 0.0, self.length)))
            object.__setattr__(self, "_kdtree", tree)
        return tree



def make_route(seed: int, length_m: float, closed: bool = False) -> Route:
    """A random route of (about, for closed) ``length_m`` metres with turns, deterministic for ``seed``.

    Open: straight runs of 12-30 m joined by arcs of 8-16 m radius turning 25-90 degrees either way.
    Closed: a smooth, star-shaped counter-clockwise loop (its left side is the inside) of perimeter length_m.
    """
    if length_m < 4 * _STEP_M:
        raise ValueError(f"route length must be at least {4 * _STEP_M} m, got {length_m}")
    rng = np.random.default_rng([seed, 0x5A17])
    return _closed_route(rng, length_m) if closed else _open_route(rng, length_m)


def _open_route(rng: np.random.Generator, length_m: float) -> Route:
    """Integrate a heading profile of alternating straights and constant-curvature turns."""
    n = int(round(length_m / _STEP_M))
    curvature = np.zeros(n)
    s = rng.uniform(8.0, 20.0)  # the first turn comes after a straight start
    while s < length_m:
        radius = rng.uniform(8.0, 16.0)
        turn = np.radians(rng.uniform(25.0, 90.0)) * rng.choice([-1.0, 1.0])
        arc = abs(turn) * radius
        i0, i1 = int(s / _STEP_M), int(min(s + arc, length_m) / _STEP_M)
        curvature[i0:i1] = np.sign(turn) / radius
        s += arc + rng.uniform(12.0, 30.0)
    heading = rng.uniform(-np.pi, np.pi) + np.concatenate([[0.0], np.cumsum(curvature[:-1]) * _STEP_M])
    steps = _STEP_M * np.stack([np.cos(heading), np.sin(heading)], axis=1)
    return Route(np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)]), closed=False)


def _closed_route(rng: np.random.Generator, length_m: float) -> Route:
    """A loop r(theta) = 1 + small harmonics, scaled to the requested perimeter."""
    n = max(16, int(round(length_m / _STEP_M)))
    theta = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    r = np.ones(n)
    for k in (2, 3):
        # Amplitudes this small keep the curve star-shaped and free of self-intersections.
        r += rng.uniform(0.0, 0.12) * np.cos(k * theta + rng.uniform(0, 2 * np.pi))
    pts = np.stack([r * np.cos(theta), r * np.sin(theta)], axis=1)
    perimeter = np.sum(np.hypot(*np.diff(np.vstack([pts, pts[:1]]), axis=0).T))
    return Route(pts * (length_m / perimeter), closed=True)
