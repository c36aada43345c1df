"""Per-column ray casting against the scene's primitives, and painting the hits' vertical spans into an image.

One horizontal ray per image column. First only the distance of every (column, primitive) intersection is
computed; then, for the few nearest hits of each column, their vertical span of rows, surface coordinate and
normal. Hits hidden behind nearer ones are dropped before painting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from landmarks.data.synthetic.camera import Camera, Pose
from landmarks.data.synthetic.shapes import Group, Shapes

NEAR_M = 0.05  # hits closer than this are ignored (the camera is inside or touching the primitive)


@dataclass
class Hits:
    """Per column, the K nearest visible ray hits sorted by distance: arrays (W, K); missing hits have t = inf.

    t: horizontal distance (depth order); tz: distance used for heights along the span (ellipsoids: their centre
    plane); r0/r1: first and last image row the hit covers (r0 > r1: none); s: surface coordinate; nx, ny:
    horizontal normal; prim: attribute row (walls, then cylinders, then ellipsoids).
    """

    t: np.ndarray
    tz: np.ndarray
    r0: np.ndarray
    r1: np.ndarray
    s: np.ndarray
    nx: np.ndarray
    ny: np.ndarray
    prim: np.ndarray


def cast(shapes: Shapes, pose: Pose, bearings: np.ndarray, camera: Camera) -> Hits:
    """Intersect one ray per column (world ``bearings``) with every primitive; keep the visible hits per column."""
    c = np.array([pose.x, pose.y])
    dx, dy = np.cos(bearings)[:, None], np.sin(bearings)[:, None]
    groups = shapes.groups()
    t = np.concatenate([f(g, c, dx, dy) for f, g in zip(_DISTANCE, groups)], axis=1)
    order = _nearest(t, _max_finite(t))
    t = np.take_along_axis(t, order, axis=1)
    shape = t.shape
    tz, top, bot = np.full(shape, np.inf), np.full(shape, np.inf), np.full(shape, -np.inf)
    s, nx, ny = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    lo = 0
    for f, g in zip(_DETAIL, groups):
        i, k = np.nonzero((order >= lo) & (order < lo + len(g)) & np.isfinite(t))
        out = f(g, order[i, k] - lo, t[i, k], c, dx[i, 0], dy[i, 0], camera)
        for a, v in zip((tz, top, bot, s, nx, ny), out):
            a[i, k] = v
        lo += len(g)
    # Rows covered: the pixel centres inside [top, bot], clipped to the image.
    r0 = np.clip(np.ceil(top), 0, camera.height).astype(np.int32)
    r1 = np.clip(np.floor(bot), -1, camera.height - 1).astype(np.int32)
    keep = _drop_hidden(t, r0, r1, camera.height)
    f32 = lambda a: np.take_along_axis(a, keep, axis=1).astype(np.float32)  # noqa: E731
    i32 = lambda a: np.take_along_axis(a, keep, axis=1)  # noqa: E731
    return Hits(f32(t), f32(tz), i32(r0), i32(r1), f32(s), f32(nx), f32(ny), i32(order))


def _max_finite(t: np.ndarray) -> int:
    return int(np.isfinite(t).sum(axis=1).max()) if t.size else 0


def _nearest(t: np.ndarray, k: int) -> np.ndarray:
    """Indices (W, k) of the k smallest entries of each row of t, in increasing order."""
    if k == 0:
        return np.zeros((len(t), 0), np.int64)
    if k < t.shape[1]:
        part = np.argpartition(t, k - 1, axis=1)[:, :k]
        return np.take_along_axis(part, np.argsort(np.take_along_axis(t, part, axis=1), axis=1, kind="stable"), 1)
    return np.argsort(t, axis=1, kind="stable")


def _drop_hidden(t, r0, r1, height: int) -> np.ndarray:
    """Mark hits whose rows are all covered by nearer hits as missing (in place: t = inf, no rows) and return
    the order (W, K') that moves the remaining ones to the front, so ``paint`` has fewer layers to fill.

    Keeps, per column, one interval [lo, hi] known to be covered (the union of nearer spans while they touch).
    """
    lo = np.full(len(t), height, np.int32)
    hi = np.full(len(t), -1, np.int32)
    for k in range(t.shape[1]):
        a, b = r0[:, k], r1[:, k]
        hidden = ((a >= lo) & (b <= hi)) | (a > b)
        t[hidden, k], r0[hidden, k], r1[hidden, k] = np.inf, height, -1
        touch = ~hidden & (a <= hi + 1) & (b >= lo - 1)
        replace = ~hidden & ~touch & ((b - a) > (hi - lo))
        lo = np.where(touch, np.minimum(lo, a), np.where(replace, a, lo))
        hi = np.where(touch, np.maximum(hi, b), np.where(replace, b, hi))
    return _nearest(t, _max_finite(t))


def _span(t, z0, z1, camera: Camera):
    """Rows (top, bottom) covered by heights z0..z1 at horizontal distance t."""
    h, cy, fv = camera.height_m, camera.cy, camera.fv
    return cy - fv * (z1 - h) / t, cy - fv * (z0 - h) / t


# Distances (W, n) from the camera c along the column rays (dx, dy) to each primitive; inf where it misses.

def _wall_distance(g: Group, c, dx, dy):
    p0, e = g.geom[:, 0:2], g.geom[:, 2:4] - g.geom[:, 0:2]
    qx, qy = p0[:, 0] - c[0], p0[:, 1] - c[1]
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = dx * e[:, 1] - dy * e[:, 0]
        t = (qx * e[:, 1] - qy * e[:, 0]) / denom
        u = (qx * dy - qy * dx) / denom  # position along the wall, 0..1
    return np.where((t > NEAR_M) & (u >= 0.0) & (u <= 1.0), t, np.inf)


def _cylinder_distance(g: Group, c, dx, dy):
    qx, qy, r = g.geom[:, 0] - c[0], g.geom[:, 1] - c[1], g.geom[:, 2]
    b = dx * qx + dy * qy
    perp2 = qx * qx + qy * qy - b * b
    t = b - np.sqrt(np.maximum(r * r - perp2, 0.0))
    return np.where((perp2 < r * r) & (t > NEAR_M), t, np.inf)


def _ellipsoid_distance(g: Group, c, dx, dy):
    """Distance to the front of the ellipsoid's widest horizontal cut (its equator), the depth it is sorted by."""
    qx, qy, a = g.geom[:, 0] - c[0], g.geom[:, 1] - c[1], g.geom[:, 3]
    b = dx * qx + dy * qy
    perp2 = qx * qx + qy * qy - b * b
    t = b - np.sqrt(np.maximum(a * a - perp2, 0.0))
    return np.where((perp2 < a * a) & (t > NEAR_M), t, np.inf)


# Details of individual hits: primitive j of the group, hit at distance t by the ray (dx, dy) (all 1-D).
# Each returns (tz, top, bottom, s, nx, ny).

def _wall_detail(g: Group, j, t, c, dx, dy, camera: Camera):
    p0, e = g.geom[j, 0:2], g.geom[j, 2:4] - g.geom[j, 0:2]
    length = np.hypot(e[:, 0], e[:, 1])
    along = np.hypot(c[0] + t * dx - p0[:, 0], c[1] + t * dy - p0[:, 1])
    top, bot = _span(t, g.geom[j, 4], g.geom[j, 5], camera)
    return t, top, bot, along, e[:, 1] / length, -e[:, 0] / length


def _cylinder_detail(g: Group, j, t, c, dx, dy, camera: Camera):
    r = g.geom[j, 2]
    nx, ny = (c[0] + t * dx - g.geom[j, 0]) / r, (c[1] + t * dy - g.geom[j, 1]) / r
    top, bot = _span(t, g.geom[j, 3], g.geom[j, 4], camera)
    return t, top, bot, np.arctan2(ny, nx) * r, nx, ny


def _ellipsoid_detail(g: Group, j, t, c, dx, dy, camera: Camera):
    """The ray's vertical plane cuts the ellipsoid in an ellipse (half-chord rho, half-height rho * b / a); its
    span of rows lies between the two tangents from the camera, found exactly by scaling it to a circle."""
    mx, my, mz, a, bv = (g.geom[j, i] for i in range(5))
    b = dx * (mx - c[0]) + dy * (my - c[1])  # distance to the cut's centre
    rho = np.maximum(b - t, 1e-9)  # half-chord of the cut (t = b - rho); > 0 except for grazing rays
    half_z = bv * rho / a
    zc = (mz - camera.height_m) * rho / half_z  # the cut's centre height in the scaled (circular) frame
    phi, alpha = np.arctan2(zc, b), np.arcsin(np.clip(rho / np.hypot(b, zc), 0.0, 1.0))
    lim = np.pi / 2 - 1e-6
    top = camera.cy - camera.fv * np.tan(np.clip(phi + alpha, -lim, lim)) * half_z / rho
    bot = camera.cy - camera.fv * np.tan(np.clip(phi - alpha, -lim, lim)) * half_z / rho
    nx, ny = (c[0] + t * dx - mx) / a, (c[1] + t * dy - my) / a
    return b, top, bot, np.arctan2(ny, nx) * a, nx, ny


_DISTANCE = (_wall_distance, _cylinder_distance, _ellipsoid_distance)
_DETAIL = (_wall_detail, _cylinder_detail, _ellipsoid_detail)


def paint(hits: Hits, camera: Camera) -> np.ndarray:
    """(H, W) int16: for each pixel the index k of the nearest hit whose span covers it, or -1 (background).

    Painted far to near, so nearer spans overwrite farther ones; each layer only touches the rows it spans.
    """
    rows = np.arange(camera.height, dtype=np.int32)[:, None]
    layer = np.full((camera.height, camera.width), -1, np.int16)
    for k in range(hits.t.shape[1] - 1, -1, -1):
        a, b = hits.r0[:, k], hits.r1[:, k]
        lo, hi = int(a.min()), int(b.max()) + 1
        if lo < hi:
            np.putmask(layer[lo:hi], (rows[lo:hi] >= a) & (rows[lo:hi] <= b), np.int16(k))
    return layer
