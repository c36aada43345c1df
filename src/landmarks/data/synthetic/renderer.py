"""Render the world from any pose at any time: per-column ray casting in the ground plane, vertical spans, shading.

For each image column one horizontal ray is cast (``Camera.column_bearings``) against every wall segment,
cylinder and ellipsoid in view. Each hit covers a vertical span of rows (from the primitive's top and bottom
heights through the projection ``v = cy - fv (z - h) / r``); a pixel shows the nearest hit whose span covers it,
else the ground (below the horizon), the skyline or the sky. Everything a pixel's colour depends on is a
function of its ray (world bearing and elevation) and the camera position, which is why rotating the camera
by an integer number of pixels shifts the image by exactly that many columns.
"""

from __future__ import annotations

import zlib

import cv2
import numpy as np

from landmarks.data.synthetic.background import shade_far, shade_ground
from landmarks.data.synthetic.camera import Camera, Pose, wrap_angle
from landmarks.data.synthetic.labels import GROUND, SKY, SKYLINE
from landmarks.data.synthetic.raycast import Hits, cast, paint
from landmarks.data.synthetic.shading import Context, Surface, detail, shade
from landmarks.data.synthetic.shapes import Group, Shapes
from landmarks.data.synthetic.lighting import Lighting
from landmarks.data.synthetic.world import SHADOW_CELL_M, World

MAX_RANGE_M = 150.0  # beyond this primitives are not drawn (the haze has all but hidden them)
HAZE_M = 350.0  # distance over which contrast falls by 1/e (on a dry day; rain shortens it)
RAIN_HAZE = 3.0  # a wet day's haze distance is HAZE_M / (1 + RAIN_HAZE)

# The camera (see lighting's docstring): sensor full well and read noise in electrons at the base gain, motion blur
# per unit of extra exposure time (px at 640 wide: the robot drives and yaws during the exposure), bloom.
FULL_WELL_E = 4000.0
READ_NOISE_E = 4.0
BLUR_PX = 2.5
BLOOM = 0.12  # share of the light above saturation that spreads into a halo
BLOOM_SIGMA_PX = 6.0  # at 640 wide


def render(world: World, pose, time: float, camera: Camera = Camera(), noise_seed: int | None = None):
    """Render ``world`` from ``pose`` (a Pose or (x, y, heading)) at UNIX ``time``.

    Returns (rgb uint8 (H, W, 3), labels int32 (H, W)); see the package docstring for the label encoding.
    ``noise_seed``: seed of the sensor noise (None: no noise, for exact comparisons). Any pose works, on or off
    the route; a camera inside a building or car sees through it (walls are visible from outside only).
    """
    pose = pose if isinstance(pose, Pose) else Pose(*map(float, pose))
    light = world.lighting_at(time)
    shapes = visible(world.shapes_at(time, light.daylight), pose, camera)
    bearings = camera.column_bearings(pose.heading)
    hits = cast(shapes, pose, bearings, camera)
    layer = paint(hits, camera)

    lamps = _nearest_lamps(world.lamps, pose, light.lamp_level)
    shadow = world.sun_shadow(time, light.sun_dir) if light.sun_rgb.max() > 0 else None
    ctx = Context(world.tile, world.cells, light, lamps, world.seed, shadow,
                  (float(world.ground.origin[0]), float(world.ground.origin[1])), SHADOW_CELL_M)
    H, W = camera.height, camera.width
    rgb = np.empty((H * W, 3), np.float32)
    labels = np.empty(H * W, np.int32)
    flat = layer.ravel()
    _background(world, ctx, np.flatnonzero(flat < 0), pose, bearings, camera, time, rgb, labels)
    _surfaces(ctx, shapes.attributes(), hits, flat, pose, bearings, camera, rgb, labels)
    return finish(rgb.reshape(H, W, 3), light, noise_seed), labels.reshape(H, W)


def _nearest_lamps(lamps: np.ndarray, pose: Pose, level: float, n: int = 4, reach_m: float = 30.0) -> np.ndarray:
    """The (at most n) street lamps within reach_m of the camera that are on: the ones whose light shows."""
    if level <= 0 or len(lamps) == 0:
        return lamps[:0]
    dist = np.hypot(lamps[:, 0] - pose.x, lamps[:, 1] - pose.y)
    near = np.argsort(dist)[:n]
    return lamps[near[dist[near] < reach_m]]


def visible(shapes: Shapes, pose: Pose, camera: Camera) -> Shapes:
    """The primitives that may appear in the image: in range, inside the field of view, walls facing the camera."""
    c = np.array([pose.x, pose.y])
    half_fov = np.radians(camera.hfov_deg) / 2 + 1.0 / camera.px_per_rad
    keep = []
    for kind, g in zip(("walls", "cylinders", "ellipsoids"), shapes.groups()):
        if kind == "walls":
            p0, p1 = g.geom[:, 0:2], g.geom[:, 2:4]
            centre, radius = (p0 + p1) / 2, np.hypot(*(p1 - p0).T) / 2
            e = p1 - p0
            facing = e[:, 1] * (c[0] - p0[:, 0]) - e[:, 0] * (c[1] - p0[:, 1]) > 0  # right-hand normal . (c - p0)
        else:
            centre, radius, facing = g.geom[:, 0:2], g.geom[:, 2 if kind == "cylinders" else 3], True
        rel = centre - c
        dist = np.hypot(rel[:, 0], rel[:, 1])
        spread = np.arcsin(np.clip(radius / np.maximum(dist, 1e-9), 0.0, 1.0))
        ahead = np.abs(wrap_angle(np.arctan2(rel[:, 1], rel[:, 0]) - pose.heading)) <= half_fov + spread
        keep.append(g.take(facing & (dist - radius < MAX_RANGE_M) & ((dist <= radius) | ahead)))
    return Shapes(*keep)


def _background(world: World, ctx: Context, idx, pose: Pose, bearings, camera: Camera, time: float, rgb, labels):
    """Shade pixels ``idx`` (flat) that hit nothing: ground below the horizon, skyline and sky above it.

    Everything that depends only on the row (elevation, ground distance, haze) is computed once per row.
    """
    W, H, cy, fv = camera.width, camera.height, camera.cy, camera.fv
    row, col = np.divmod(idx, W)
    rows = np.arange(H, dtype=np.float32)
    cos_b, sin_b = np.cos(bearings).astype(np.float32), np.sin(bearings).astype(np.float32)
    up = row <= cy

    sky_idx, r_, c_ = idx[up], row[up], col[up]
    elev = np.arctan((np.float32(cy) - rows) / np.float32(fv))[r_]
    colour, on_skyline = shade_far(ctx, world.skyline, bearings[c_], cos_b[c_], sin_b[c_], elev, time)
    rgb[sky_idx] = colour
    labels[sky_idx] = np.where(on_skyline, SKYLINE, SKY)

    g_idx, r_, c_ = idx[~up], row[~up], col[~up]
    with np.errstate(divide="ignore"):
        dist_row = np.float32(fv * camera.height_m) / np.maximum(rows - np.float32(cy), 0.0)  # inf above
    r = dist_row[r_]
    x, y = np.float32(pose.x) + r * cos_b[c_], np.float32(pose.y) + r * sin_b[c_]
    # A ground pixel is r / fv wide and r^2 / (fv h) deep; fade texture detail by a size between the two.
    fp_row = dist_row / np.float32(fv) * np.sqrt(np.maximum(dist_row / np.float32(camera.height_m), 1.0))
    grazing = (np.float32(camera.height_m) / np.minimum(dist_row, np.float32(1e6)))[r_]
    shaded = shade_ground(ctx, world.ground, x, y, lambda feature_m: detail(feature_m, fp_row)[r_], grazing)
    rgb[g_idx] = _haze(ctx, shaded, np.exp(-dist_row / np.float32(_haze_m(ctx.light)))[r_])
    labels[g_idx] = GROUND


def _surfaces(ctx: Context, attrs: Group, hits: Hits, flat, pose: Pose, bearings, camera: Camera, rgb, labels):
    """Shade the pixels covered by a hit, material by material."""
    idx = np.flatnonzero(flat >= 0)
    if len(idx) == 0:
        return
    W, K = camera.width, hits.t.shape[1]
    h = (idx % W) * K + flat[idx]  # the hit each pixel shows, as a flat index into the (W, K) hit arrays
    prim = hits.prim.ravel()[h]
    material = attrs.material[prim]
    order = np.argsort(material, kind="stable")  # group pixels by material: each shader gets contiguous slices
    idx, h, prim, material = idx[order], h[order], prim[order], material[order]
    row, col = np.divmod(idx, W)
    t = hits.t.ravel()[h]
    z = np.float32(camera.height_m) - (row - np.float32(camera.cy)).astype(np.float32) * (
        hits.tz.ravel()[h] * np.float32(1.0 / camera.fv))
    cos_b, sin_b = np.cos(bearings).astype(np.float32), np.sin(bearings).astype(np.float32)
    x, y = np.float32(pose.x) + t * cos_b[col], np.float32(pose.y) + t * sin_b[col]
    surf = Surface(prim, t, hits.s.ravel()[h], z, hits.nx.ravel()[h], hits.ny.ravel()[h], x, y,
                   t * np.float32(1.0 / camera.fv))
    fade = np.exp(-hits.t.ravel() / np.float32(_haze_m(ctx.light)))  # per hit, not per pixel
    bounds = np.flatnonzero(np.diff(material)) + 1
    for lo, hi in zip(np.concatenate([[0], bounds]), np.concatenate([bounds, [len(idx)]])):
        part = Surface(*(getattr(surf, f)[lo:hi] for f in Surface.__dataclass_fields__))
        rgb[idx[lo:hi]] = _haze(ctx, shade(int(material[lo]), part, attrs, ctx), fade[h[lo:hi]])
    labels[idx] = attrs.label[prim]


def _haze_m(light: Lighting) -> float:
    return HAZE_M / (1.0 + RAIN_HAZE * light.wetness)


def _haze(ctx: Context, rgb, fade):
    """Atmospheric perspective: blend towards the horizon colour, keeping the fraction ``fade`` (n,) of ``rgb``."""
    horizon = ctx.light.horizon_rgb.astype(np.float32)
    rgb -= horizon  # in place: these buffers are large and fresh, allocating more costs as much as the maths
    rgb *= fade[:, None]
    rgb += horizon
    return rgb


def finish(rgb_linear: np.ndarray, light: Lighting, noise_seed: int | None) -> np.ndarray:
    """The camera: exposure (``light.gain``), motion blur over the exposure time, bloom around what saturates,
    photon shot noise and read noise amplified by the sensor gain, gamma 1/2.2, uint8.

    Everything but the noise is deterministic; by day (no blur, no bloom) rotating the camera by whole pixels
    shifts the image by exactly as many columns. ``noise_seed`` None: no sensor noise.
    """
    H, W = rgb_linear.shape[:2]
    out = rgb_linear * np.float32(light.gain)
    blur = int(round(1.0 + BLUR_PX * (light.exposure_time - 1.0) * W / 640.0))
    if blur > 1:  # the robot drives and yaws during a long exposure: a horizontal smear
        cv2.blur(out, (blur, 1), dst=out, borderType=cv2.BORDER_REFLECT)
    if light.lamp_level > 0 and out.max() > 1.0:  # glare: the night's lights spread into halos (lamp heads, windows)
        excess = np.minimum(np.maximum(out - 1.0, 0.0), 8.0)
        small = cv2.resize(excess, (max(1, W // 4), max(1, H // 4)), interpolation=cv2.INTER_AREA)
        small = cv2.GaussianBlur(small, (0, 0), BLOOM_SIGMA_PX * W / 640.0 / 4.0)
        out += np.float32(BLOOM) * cv2.resize(small, (W, H), interpolation=cv2.INTER_LINEAR)
    np.clip(out, 0.0, 1.0, out=out)
    if noise_seed is not None:
        # Shot noise (variance proportional to the signal) and read noise, in electrons of a FULL_WELL_E sensor
        # whose gain divides its effective full well. Uniform noise from random bytes (std 73.9 per byte) with
        # that std: much cheaper than drawing normals.
        g = light.iso_gain / FULL_WELL_E
        std = out * np.float32(g)
        std += np.float32((READ_NOISE_E * g) ** 2)
        np.sqrt(std, out=std)
        noise = np.frombuffer(np.random.default_rng(noise_seed).bytes(out.size), np.int8).astype(np.float32)
        noise *= np.float32(1.0 / 73.9)
        out += noise.reshape(out.shape) * std
        np.clip(out, 0.0, 1.0, out=out)
    np.power(out, np.float32(1 / 2.2), out=out)
    return cv2.convertScaleAbs(out, alpha=255.0)  # x 255, round, saturate to uint8 in one pass


def noise_seed_for(seed: int, image_id: str) -> int:
    """A stable sensor-noise seed for an image (independent of Python's per-process string hashing)."""
    return (int(seed) & 0xFFFFFFFF) << 32 | zlib.crc32(image_id.encode())
