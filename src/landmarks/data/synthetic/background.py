"""What the rays that hit no primitive see: the ground below the horizon, the skyline and the sky above it.

The sky and the skyline are at infinity: their colour is a function of the ray's world bearing and elevation
only (clouds also of time), so they show no parallax and shift by exactly the heading change. The ground is a
function of the world point the ray hits, so its texture moves with the camera.
"""

from __future__ import annotations

import numpy as np

from landmarks.data.synthetic.layout import FAR_M, GroundGrid
from landmarks.data.synthetic.shading import WARM_WINDOW, Context, illuminate, noise
from landmarks.data.synthetic.texture import hash_unit, lattice, sample, smoothstep
from landmarks.data.synthetic.world import Skyline

CLOUD_HEIGHT_M = 1500.0
CLOUD_TEXEL_M = 40.0
WIND_MPS = (6.0, 2.5)
SKYLINE_DISTANCE_M = 600.0  # nominal, for the size of its windows; it is rendered at infinity

# Ground zones by distance from the route (see layout's cross-section).
ROAD_M, KERB_M, PAVEMENT_M = 3.5, 3.7, 5.8


def shade_far(ctx: Context, skyline: Skyline, bearing, cos_b, sin_b, elev, time: float):
    """Linear RGB (n, 3) of sky/skyline rays, and a skyline mask (n,).

    bearing: world bearing (float64, for the skyline lookup); cos_b, sin_b: its cosine and sine; elev: the ray's
    elevation (>= 0, radians).
    """
    rgb = _sky(ctx, cos_b, sin_b, elev, time)
    bins = skyline.bin_of(bearing)
    on = elev < skyline.top[bins]
    if on.any():
        rgb[on] = _skyline(ctx, skyline, bearing[on], elev[on], bins[on])
    return rgb, on


def _sky(ctx: Context, cos_b, sin_b, elev, time: float) -> np.ndarray:
    light = ctx.light
    g = (1.0 - np.exp(elev * np.float32(-1 / 0.3)))[:, None]
    horizon = light.horizon_rgb.astype(np.float32)
    rgb = horizon + (light.zenith_rgb.astype(np.float32) - horizon) * g

    # Clouds: noise on a horizontal plane CLOUD_HEIGHT_M up, drifting with the wind; faded at the horizon.
    reach = np.float32(CLOUD_HEIGHT_M) / np.maximum(np.tan(elev), np.float32(0.05))
    period = CLOUD_TEXEL_M * ctx.tile.shape[0]  # reduce the drift modulo the tile: remap needs small coordinates
    u = cos_b * reach + np.float32((WIND_MPS[0] * time) % period)
    v = sin_b * reach + np.float32((WIND_MPS[1] * time) % period)
    n = noise(ctx, u, v, CLOUD_TEXEL_M, 11)
    thresh = 0.9 - 1.5 * light.cloudiness
    # At night the clouds are as dark as the sky: no texture the camera can see (fade them out with the daylight).
    cover = (smoothstep(thresh, thresh + 0.6, n[:, 1] + 0.5 * n[:, 0]) * smoothstep(0.0, 0.08, elev)
             * np.float32(light.daylight))[:, None]
    cloud = (1.5 * light.ambient_rgb + 0.55 * light.sun_rgb + 0.03 * light.daylight + 0.004).astype(np.float32)
    rgb += (cloud * (0.8 + 0.2 * n[:, 2:3]) - rgb) * cover

    # The sun: a bright disc and a halo, dimmed by the clouds in front of it.
    if light.sun_rgb.max() > 0:
        sx, sy, sz = (float(c) for c in light.sun_dir)
        cos_ang = np.cos(elev) * (cos_b * sx + sin_b * sy) + np.sin(elev) * sz
        halo = 0.6 * np.exp((cos_ang - 1.0) * 3000.0) + 0.25 * np.exp((cos_ang - 1.0) * 25.0)
        rgb += light.sun_rgb.astype(np.float32) * (halo[:, None] * (1.0 - 0.85 * cover))
    return rgb


def _skyline(ctx: Context, skyline: Skyline, bearing, elev, bins) -> np.ndarray:
    """Hazy distant blocks, a little darker than the horizon sky by day, with a grid of windows lit at night."""
    light = ctx.light
    block = skyline.block[bins]
    # By night the blocks melt into the dark sky: only their lit windows show.
    tone = (1.0 - (0.45 - 0.3 * hash_unit(ctx.seed, block, 21)) * light.daylight).astype(np.float32)
    rgb = light.horizon_rgb.astype(np.float32) * tone[:, None] * np.float32([0.92, 0.95, 1.0])
    u = np.mod(bearing, 2 * np.pi) * SKYLINE_DISTANCE_M / 2.4
    v = elev * SKYLINE_DISTANCE_M / 3.2
    iu, iv = np.floor(u), np.floor(v)
    window = ((u - iu > 0.35) & (u - iu < 0.7) & (v - iv > 0.3) & (v - iv < 0.7) & (iv >= 1)
              & (elev < skyline.top[bins] - 0.004))
    if window.any():
        rgb[window] *= 0.85
        # The distant city's lights: the same windows every night (offices, stairwells), on while the lamps are.
        h = hash_unit(ctx.seed, block[window], iu[window].astype(np.int64), iv[window].astype(np.int64))
        lit = h < 0.5 * light.lamp_level
        glow = np.zeros((window.sum(), 3), np.float32)
        glow[lit] = WARM_WINDOW * (0.5 * (1.0 - 0.95 * light.daylight))
        rgb[window] += glow
    return rgb


def shade_ground(ctx: Context, grid: GroundGrid, x, y, lod, grazing=None) -> np.ndarray:
    """Lit linear RGB (n, 3) of the ground at points (x, y).

    ``lod(feature_m)``: per point, how visible (0..1) a texture feature of that size is (see shading.detail).
    ``grazing`` (n,): tangent of the viewing ray's angle below the horizon (for wet ground's reflection).
    Structures' shadows fall on it by day (``Context.sunlit``). On a wet day the ground is darker, its texture
    weaker, and it reflects the sky, more so at grazing angles (far away).
    The road: asphalt with cracks, stains and repairs, dashed lane lines 1.7 m either side of the route and
    solid edge lines; a kerb; paving tiles on the pavement; grass with tufts and bare patches beyond.
    """
    ox, oy, inv = float(grid.origin[0]), float(grid.origin[1]), 1.0 / grid.cell  # python floats keep float32
    f = sample(grid.fields, (x - ox) * inv - 0.5, (y - oy) * inv - 0.5, wrap=False, border=FAR_M)
    d, along = f[:, 0], f[:, 1]
    fine, coarse = noise(ctx, x, y, 0.012, 3), noise(ctx, x, y, 0.1, 5)
    n_fine = lod(0.03) * (fine[:, 0] + 0.6 * fine[:, 3])

    grey = 0.14 + 0.03 * n_fine + 0.025 * coarse[:, 1]
    grey = np.where(coarse[:, 2] > 1.2, grey * 0.75, grey)  # tar repairs
    crack = np.abs(fine[:, 1]) < 0.05 * lod(0.02)  # thin dark lines along an iso-contour of the noise
    grey = np.where(crack, grey * 0.55, grey)
    spots_lod = lod(0.15)
    spots = spots_lod * smoothstep(1.6, 2.2, np.abs(coarse[:, 3]))  # stains and loose stones
    grey = grey * (1.0 + np.where(coarse[:, 3] > 0, np.float32(0.8), np.float32(-0.5)) * spots)
    paint = ((d > 3.05) & (d < 3.2)) | ((d > 1.62) & (d < 1.76) & (np.mod(along, 4.5) < 2.0))
    paint &= coarse[:, 0] > -1.3  # worn patches
    grey = np.where(paint, 0.6 + 0.05 * n_fine, grey)
    albedo = grey[:, None] * np.float32([1.0, 1.0, 1.03])

    kerb = (d >= ROAD_M) & (d < KERB_M)
    albedo[kerb] = (0.45 + 0.04 * n_fine[kerb])[:, None]

    pave = (d >= KERB_M) & (d < PAVEMENT_M)
    if pave.any():
        px, py = x[pave] / 0.45, y[pave] / 0.45
        ix, iy = np.floor(px), np.floor(py)
        tone = 0.8 + 0.4 * lattice(ctx.cells, ix.astype(np.int64), iy.astype(np.int64), 31)
        joint = ((px - ix) < 0.06) | ((py - iy) < 0.06)
        t = tone * (1.0 - 0.55 * lod(0.05)[pave] * joint) * (1.0 + 0.07 * n_fine[pave])
        albedo[pave] = t[:, None] * np.float32([0.42, 0.40, 0.37])

    grass = d >= PAVEMENT_M
    if grass.any():
        c, fn = coarse[grass], n_fine[grass]
        tufts = spots_lod[grass] * smoothstep(1.4, 2.0, np.abs(c[:, 0]))  # light and dark tufts
        tufts *= np.where(c[:, 0] > 0, np.float32(0.9), np.float32(-0.5))
        green = np.float32([0.15, 0.25, 0.07]) * (0.75 + 0.2 * c[:, 1] + 0.35 * fn + tufts)[:, None]
        dirt = np.float32([0.30, 0.24, 0.16]) * (0.85 + 0.2 * fn)[:, None]
        bare = smoothstep(0.6, 1.0, c[:, 3])[:, None]
        albedo[grass] = green * (1.0 - bare) + dirt * bare
    wet = ctx.light.wetness
    if wet > 0:  # water fills the texture's pores: darker and flatter
        mean = albedo.mean(axis=0, keepdims=True)
        albedo += (mean - albedo) * np.float32(0.45 * wet)
        albedo *= np.float32(1.0 - 0.45 * wet)
    rgb = illuminate(ctx, albedo, x, y, np.zeros_like(x), nz=1.0, sunlit=ctx.sunlit(x, y))
    if wet > 0 and grazing is not None:  # a Fresnel-like sky reflection, stronger towards grazing angles
        fresnel = (0.05 + 0.5 * np.exp(-grazing * np.float32(6.0))) * np.float32(wet)
        sky = (0.5 * ctx.light.horizon_rgb + 0.5 * ctx.light.zenith_rgb).astype(np.float32)
        rgb += fresnel[:, None] * sky
    return rgb
