"""The synthetic camera: an equiangular (cylindrical) projection, and the camera pose.

World frame: x east, y north, z up, metres. Heading is the camera's optical axis in the ground plane, radians,
counter-clockwise from +x (standard math convention: increasing heading = turning left).

Projection of a scene point at world bearing ``b`` (``atan2(dy, dx)`` from the camera), horizontal distance
``r`` and height ``z``::

    u = cx + wrap(heading - b) * px_per_rad        (column; points to the left of the axis have small u)
    v = cy - fv * (z - height_m) / r               (row; the horizon is row cy)

so turning left by ``d`` radians moves every scene point ``d * px_per_rad`` columns to the RIGHT, exactly, at
every row and distance. That is what makes the ground-truth shift exact:
``gt = x(query) - x(map) = wrap(heading_query - heading_map) * px_per_rad`` for points at infinity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Pose:
    """Camera position (x, y) in metres and heading in radians (CCW from +x)."""

    x: float
    y: float
    heading: float


@dataclass(frozen=True)
class Camera:
    """Image size, horizontal field of view and mounting height of the equiangular camera.

    Pixel centres are at integer (u, v); the optical axis passes through (cx, cy), the image centre. The vertical
    focal length equals px_per_rad, so pixels are square at the image centre.
    """

    width: int = 640
    height: int = 320
    hfov_deg: float = 70.0
    height_m: float = 1.0

    def __post_init__(self) -> None:
        if self.width < 2 or self.height < 2:
            raise ValueError(f"camera image too small: {self.width} x {self.height}")
        if not 1.0 <= self.hfov_deg <= 359.0:
            raise ValueError(f"camera hfov_deg must be in [1, 359], got {self.hfov_deg}")
        if self.height_m <= 0:
            raise ValueError(f"camera height_m must be positive, got {self.height_m}")

    @property
    def px_per_rad(self) -> float:
        return self.width / math.radians(self.hfov_deg)

    @property
    def fv(self) -> float:
        return self.px_per_rad

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2.0

    def column_bearings(self, heading: float) -> np.ndarray:
        """World bearing (radians, unwrapped) of the ray through the centre of each column, shape (width,)."""
        return heading - (np.arange(self.width) - self.cx) / self.px_per_rad

    def column_of(self, bearing, heading: float):
        """Column at which a world bearing appears (inverse of ``column_bearings``; may lie outside the image)."""
        return self.cx + wrap_angle(heading - np.asarray(bearing)) * self.px_per_rad


def wrap_angle(a):
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi
