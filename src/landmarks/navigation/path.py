"""The taught path as the repeat sees it: dense samples of position, heading and curvature by arc length.

``TaughtPath`` is the reference for everything in a teach-and-repeat run: the teach records its velocity
commands from the curvature, the repeat replays them by odometric distance, and the errors of a repeat are
measured against its samples (distance to the nearest sample, signed by the path's left side).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

DS_M = 0.05  # sample spacing: lateral errors are exact to well under a centimetre at this spacing


def wrap_angle(a):
    """Wrap angles (radians) to [-pi, pi)."""
    return (np.asarray(a, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True, eq=False)
class TaughtPath:
    """A path sampled every ``ds`` metres of arc length, from its start (s = 0) to its end (s = length).

    s: (N,) arc lengths, 0 .. length inclusive (a closed path's last sample repeats its first position, with the
        heading one full turn on, so interpolation needs no special case at the seam).
    xy: (N, 2) positions in metres. heading: (N,) unwrapped tangent headings (radians, CCW from +x).
    curvature: (N,) d heading / ds in 1/m (positive: turning left).
    closed: a closed path is driven in laps; arc lengths beyond ``length`` wrap around.
    """

    s: np.ndarray
    xy: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray
    closed: bool

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @classmethod
    def from_route(cls, route, start_m: float = 0.0, length_m: float | None = None, ds: float = DS_M) -> "TaughtPath":
        """Sample ``route`` (anything with ``pose(s)``, ``heading(s)``, ``length`` and ``closed``, such as
        ``landmarks.data.synthetic.Route``) from ``start_m`` on.

        length_m: None: the whole route (closed if the route is); a number: an open path of that length (on a
            closed route it may start anywhere and run across the route's seam).
        """
        closed = bool(route.closed) and length_m is None
        length = float(route.length if length_m is None else length_m)
        if length <= 2 * ds:
            raise ValueError(f"path length must exceed {2 * ds} m, got {length}")
        if not route.closed and (start_m < 0 or start_m + length > route.length + 1e-9):
            raise ValueError(f"open route of {route.length:.1f} m has no {length:.1f} m from {start_m:.1f} m on")
        if route.closed and length > route.length + 1e-9:
            raise ValueError(f"a path of {length:.1f} m is longer than the {route.length:.1f} m loop")
        n = max(2, int(round(length / ds)))
        s = np.linspace(0.0, length, n + 1)
        x, y, _ = route.pose(start_m + s)
        # Central differences of the route's own smooth heading give the curvature without unwrapping trouble.
        h_ahead, h_behind = route.heading(start_m + s + ds / 2), route.heading(start_m + s - ds / 2)
        curvature = wrap_angle(h_ahead - h_behind) / ds
        heading = np.unwrap(route.heading(start_m + s))
        return cls(s=s, xy=np.stack([x, y], axis=1), heading=heading, curvature=curvature, closed=closed)

    def wrap_s(self, s):
        """Arc length on the path: modulo ``length`` when closed, clipped to [0, length] when open."""
        s = np.asarray(s, dtype=np.float64)
        return np.mod(s, self.length) if self.closed else np.clip(s, 0.0, self.length)

    def pose(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, heading wrapped to [-pi, pi)) at arc lengths ``s``."""
        s = self.wrap_s(s)
        return (np.interp(s, self.s, self.xy[:, 0]), np.interp(s, self.s, self.xy[:, 1]),
                wrap_angle(np.interp(s, self.s, self.heading)))

    def curvature_at(self, s) -> np.ndarray:
        return np.interp(self.wrap_s(s), self.s, self.curvature)

    def left_normal(self, s) -> np.ndarray:
        """Unit vectors to the left of the direction of travel at ``s``, shape (..., 2)."""
        h = self.pose(s)[2]
        return np.stack([-np.sin(h), np.cos(h)], axis=-1)

    def errors(self, xy, heading) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Errors of poses against the path: (signed lateral m, heading rad, arc length of the nearest sample).

        Lateral: the offset from the nearest path sample along its left normal (positive: left of the path).
        Heading: ``wrap(heading - path heading there)`` (positive: turned left of the path).
        """
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        _, i = self._tree().query(xy)
        s_near = self.s[i]
        lateral = np.sum((xy - self.xy[i]) * self.left_normal(s_near), axis=1)
        return lateral, wrap_angle(np.asarray(heading, dtype=np.float64).reshape(-1) - self.heading[i]), s_near

    def _tree(self) -> cKDTree:
        tree = self.__dict__.get("_kdtree")
        if tree is None:
            tree = cKDTree(self.xy)
            object.__setattr__(self, "_kdtree", tree)
        return tree
