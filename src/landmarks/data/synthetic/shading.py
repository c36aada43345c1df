"""Materials: the colour of a surface point from its surface coordinates, its primitive's attributes and the light.

Every shader gets a ``Surface`` (per-pixel arrays for the pixels of one material) and returns linear RGB
albedo, optional emission (light the surface gives off: lit windows, lamps, reflections) and optionally the
vertical component of the normal (ellipsoids); ``illuminate`` adds ambient, sun and street-lamp light. Textures
are functions of the surface coordinates (metres along the surface, height), never of image coordinates, so a
surface looks the same from every pose and the texture moves with the scene.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from landmarks.data.synthetic.lighting import Lighting
from landmarks.data.synthetic.shapes import (BRICK, CAR_BODY, CAR_GLASS, CROWN, HEAD, HEDGE, LAMP, PANEL,
                                             PERSON, PLASTER, POLE, SIGN, TRUNK, WALL, Group)
from landmarks.data.synthetic.texture import decode, lattice, sample, smoothstep  # noqa: F401 (sample: Context)

LAMP_RGB = np.array([1.0, 0.72, 0.42], np.float32)
WARM_WINDOW = np.array([1.0, 0.78, 0.45], np.float32)
COOL_WINDOW = np.array([0.80, 0.85, 1.0], np.float32)
LAMP_POWER = 0.66  # street-lamp light (linear units before the camera's gain)
LAMP_REACH_M = 9.0  # horizontal scale of a lamp's pool of light


@dataclass
class Context:
    """What every shader may read: the noise tile (uint8), the lattice table, the light, nearby lamps (L, 3),
    the world seed, and the sun's shadow on the ground (``World.sun_shadow``: a raster with its origin (x, y)
    and cell size in metres; None when the sun is down)."""

    tile: np.ndarray
    cells: np.ndarray
    light: Lighting
    lamps: np.ndarray
    seed: int
    shadow: np.ndarray | None = None
    shadow_origin: tuple[float, float] = (0.0, 0.0)
    shadow_cell: float = 1.0

    def sunlit(self, x, y) -> np.ndarray | None:
        """1 where the ground point (x, y) is in the sun, 0 in a structure's shadow; None: no shadows now."""
        if self.shadow is None:
            return None
        inv = 1.0 / self.shadow_cell
        s = sample(self.shadow, (x - self.shadow_origin[0]) * inv - 0.5, (y - self.shadow_origin[1]) * inv - 0.5,
                   wrap=False)[:, 0]
        return 1.0 - s


@dataclass
class Surface:
    """Per-pixel arrays (n,) of pixels seeing one material: attribute row, distance, surface coordinate ``s``
    (metres along the wall / around the cylinder or ellipsoid), height ``z``, horizontal normal, world (x, y),
    and ``fp``, the size of a pixel in metres at that distance (textures finer than it are faded out)."""

    prim: np.ndarray
    t: np.ndarray
    s: np.ndarray
    z: np.ndarray
    nx: np.ndarray
    ny: np.ndarray
    x: np.ndarray
    y: np.ndarray
    fp: np.ndarray


def shade(material: int, surf: Surface, attrs: Group, ctx: Context) -> np.ndarray:
    """Lit linear RGB (n, 3) of the pixels in ``surf``, which all show primitives of ``material``."""
    albedo, emission, nz = _SHADERS[material](surf, attrs, ctx)
    rgb = illuminate(ctx, albedo, surf.x, surf.y, surf.z, surf.nx, surf.ny, nz)
    if emission is not None:
        rgb += emission
    return rgb


def illuminate(ctx: Context, albedo, x, y, z, nx=0.0, ny=0.0, nz=None, sunlit=None) -> np.ndarray:
    """albedo (n, 3) x (sky ambient + sun + street lamps) on surfaces of normal (nx, ny, nz); modifies albedo.

    nz None: vertical surfaces with horizontal normal (nx, ny) arrays; nz a number: one normal for all pixels
    (the ground: nz = 1); nz an array: normals tilted up by nz (nx, ny then give the horizontal direction).
    Upward-facing surfaces see more of the sky: ambient x (0.75 + 0.25 nz). ``sunlit`` (n,) 0..1: the share of
    the sun reaching each point (cast shadows; scalar-nz surfaces only), None: all of it.
    """
    light = ctx.light
    sx, sy, sz = (float(v) for v in light.sun_dir)
    amb, sun = light.ambient_rgb.astype(np.float32), light.sun_rgb.astype(np.float32)
    if np.isscalar(nz):
        direct = sun * np.float32(max(0.0, nx * sx + ny * sy + nz * sz))
        e = amb * np.float32(0.75 + 0.25 * nz) + (direct if sunlit is None else sunlit[:, None] * direct)
    elif nz is None:
        e = np.maximum(nx * sx + ny * sy, 0.0)[:, None] * sun
        e += amb * np.float32(0.75)
    else:
        nh = np.sqrt(np.maximum(0.0, 1.0 - nz * nz))
        e = np.maximum((nx * sx + ny * sy) * nh + nz * sz, 0.0)[:, None] * sun
        e += amb * (0.75 + 0.25 * nz)[:, None]
    if light.lamp_level > 0 and len(ctx.lamps):
        # Street lamps shine downwards: a pool of light under each, inverse-square falloff times the cosine from
        # the vertical, and a shade that cuts the light off sideways (LAMP_REACH_M).
        glow = np.zeros_like(x, dtype=np.float32)
        for lx, ly, lz in ctx.lamps.tolist():  # python floats keep the arithmetic float32
            below = np.maximum(lz - z, 0.0)
            h2 = (x - lx) ** 2 + (y - ly) ** 2
            d2 = h2 + below * below + 0.01
            glow += below / ((1.0 + d2) * np.sqrt(d2)) * np.exp(h2 * np.float32(-1.0 / LAMP_REACH_M ** 2))
        e = e + (LAMP_POWER * light.lamp_level) * glow[:, None] * LAMP_RGB
    albedo *= e
    return albedo


def param(attrs: Group, surf: Surface, i: int) -> np.ndarray:
    """Parameter i of each pixel's primitive, (n,)."""
    return attrs.params[:, i][surf.prim]


def noise(ctx: Context, u, v, texel_m: float, key=0) -> np.ndarray:
    """The noise tile (n, 4) at surface coordinates (u, v) metres, ``texel_m`` metres per texel, shifted by key."""
    size = ctx.tile.shape[0]
    off = np.mod(np.asarray(key, np.float64) * 97.31, size).astype(np.float32)  # keep remap's coordinates small
    scale = np.float32(1.0 / texel_m)
    return decode(sample(ctx.tile, u * scale + off, v * scale + off * np.float32(0.61)))


def detail(feature_m: float, fp) -> np.ndarray:
    """Level of detail: 1 where a feature of ``feature_m`` spans >= 3 pixels, 0 where it is under 1 (aliasing)."""
    return smoothstep(1.0, 3.0, feature_m / fp).astype(np.float32)


def _wall(surf: Surface, attrs: Group, ctx: Context):
    """Building walls: brick, plaster or concrete panels, a plinth and cornice, ledges between floors, and a
    grid of framed windows with sills.

    The patterns only scale the wall colour (``tone``) or blend it towards a light stone colour (``stone``),
    so the (n, 3) colour is touched once at the end.
    """
    floor_h, spacing, win_w, win_h, sill, n_cols, offset, style, top = (param(attrs, surf, i) for i in range(9))
    key, s, z, fp = attrs.key[surf.prim], surf.s, surf.z, surf.fp
    n = noise(ctx, s, z, 0.025, key)
    tone = 1.0 + 0.05 * n[:, 0] + 0.1 * n[:, 2]
    stone = np.zeros_like(tone)

    brick = np.flatnonzero(style == BRICK)
    if len(brick):
        bs, bz = s[brick], z[brick]
        row = np.floor(bz * np.float32(1 / 0.075))
        u = bs * np.float32(1 / 0.23) + 0.5 * (row % 2)
        col = np.floor(u)
        vis = detail(0.075, fp[brick])
        each = 0.78 + 0.44 * lattice(ctx.cells, row.astype(np.int64), col.astype(np.int64), key[brick])
        tone[brick] *= 1.0 + vis * (each - 1.0)
        mortar = ((u - col) < 0.07) | ((bz * np.float32(1 / 0.075) - row) < 0.15)
        stone[brick] = 0.8 * vis * mortar
    panel = np.flatnonzero(style == PANEL)
    if len(panel):
        ps, pz, ph = s[panel], z[panel], floor_h[panel] / 2.0
        i, j = np.floor(ps * np.float32(1 / 1.5)), np.floor(pz / ph)
        each = 0.88 + 0.24 * lattice(ctx.cells, i.astype(np.int64), j.astype(np.int64), key[panel])
        joint = ((ps * np.float32(1 / 1.5) - i) < 0.015) | ((pz / ph - j) < 0.02)
        tone[panel] *= each * (1.0 - 0.45 * detail(0.05, fp[panel]) * joint)
    plaster = np.flatnonzero(style == PLASTER)
    if len(plaster):  # stains, and vertical grime streaks: noise stretched along the height
        streak = noise(ctx, s[plaster], z[plaster] * 0.08, 0.05, key[plaster] + 2)[:, 2]
        tone[plaster] *= 1.0 + 0.12 * n[plaster, 2] - 0.15 * smoothstep(0.0, 1.5, streak)

    tone[(z < 0.45) | (z > top - 0.3)] *= np.float32(0.75)  # plinth and cornice
    fl = np.floor(z / floor_h)
    ledge = (z - fl * floor_h < 0.14) & (z > 1.0) & (fp < 0.07)  # a light band between floors
    stone[ledge] = 0.4

    # Windows: column ci of n_cols, floor fl; (fs, fz) is the position inside the window's rectangle.
    cf = (s - offset) / spacing
    ci = np.floor(cf)
    fs = (cf - ci) * spacing - (spacing - win_w) / 2.0
    fz = z - fl * floor_h - sill
    in_col = ((ci >= 0) & (ci < n_cols) & (fs >= -0.06) & (fs <= win_w + 0.06)
              & (fl * floor_h + sill + win_h < top - 0.3))  # no windows in the parapet
    stone[in_col & (fz >= -0.09) & (fz < 0.0)] = 1.0  # sills

    albedo = attrs.colour[surf.prim] * tone[:, None]
    albedo += (np.float32([0.66, 0.64, 0.6]) - albedo) * stone[:, None]
    win = np.flatnonzero(in_col & (fs >= 0) & (fs <= win_w) & (fz >= 0) & (fz <= win_h))
    if len(win) == 0:
        return albedo, None, None
    fw = np.float32(0.07)
    ws, wz, ww, wh = fs[win], fz[win], win_w[win], win_h[win]
    frame = ((ws < fw) | (ws > ww - fw) | (wz < fw) | (wz > wh - fw)
             | (np.abs(ws - ww / 2) < fw / 2) | (np.abs(wz - 0.62 * wh) < fw / 2)) & (fp[win] < 0.05)
    albedo[win] = np.where(frame[:, None], attrs.colour2[surf.prim[win]], np.float32([0.05, 0.06, 0.07]))
    emission = np.zeros_like(albedo)
    emission[win] = _glass(ctx, ~frame, key[win], ci[win], fl[win], wz, n[win])
    return albedo, emission, None


def _glass(ctx: Context, glass, key, ci, fl, wz, n):
    """Window panes: a reflection of the sky whose brightness varies per window, blinds in some, and at night
    a warm or cool lit interior (windows keep their habits, with a little change from night to night)."""
    light = ctx.light
    ci, fl = ci.astype(np.int64), fl.astype(np.int64)
    sky = (0.6 * light.horizon_rgb + 0.4 * light.zenith_rgb).astype(np.float32)
    tone = (0.15 + 0.5 * lattice(ctx.cells, ci, fl, key, 3)) * (0.85 + 0.2 * n[:, 1])
    blinds = (lattice(ctx.cells, ci, fl, key, 4) < 0.3) & (np.mod(wz, 0.1) < 0.05)
    tone[blinds] += 0.25
    out = sky * tone[:, None]
    # Each window has its habit (how early its light goes on, how late it goes off), and each night changes it a
    # little: the windows lit at 04:00 are mostly among those lit at 22:00, and mostly the same every night.
    habit = 0.75 * lattice(ctx.cells, ci, fl, key + ctx.seed, 5) + 0.25 * lattice(ctx.cells, ci, fl, key + ctx.seed, light.night)
    lit = glass & (habit < light.lit_fraction)
    if lit.any():
        warmth = lattice(ctx.cells, ci[lit], fl[lit], key[lit], 7)
        tint = np.where((warmth < 0.75)[:, None], WARM_WINDOW, COOL_WINDOW)
        level = (1.0 - 0.9 * light.daylight) * (0.35 + 0.45 * warmth) * np.where(blinds[lit], 0.6, 1.0)
        out[lit] += tint * level[:, None] * (0.85 + 0.15 * n[lit, 0:1])
    out[~glass] = 0.0
    return out


def _pole(surf, attrs, ctx):
    n = noise(ctx, surf.s, surf.z, 0.02, attrs.key[surf.prim])
    return attrs.colour[surf.prim] * (1.0 + 0.1 * n[:, 0])[:, None], None, None


def _lamp(surf, attrs, ctx):
    glow = (1.6 * ctx.light.lamp_level) * LAMP_RGB
    return attrs.colour[surf.prim], np.broadcast_to(glow, (len(surf.t), 3)).astype(np.float32), None


def _sign(surf, attrs, ctx):
    """Square plates: red-bordered white with a bar, blue with a white arrow, or yellow with a black diamond."""
    x = 2.0 * surf.s / param(attrs, surf, 9) - 1.0
    y = 2.0 * (surf.z - 1.95) / 0.6 - 1.0
    pattern = param(attrs, surf, 0)
    ax, ay = np.abs(x), np.abs(y)
    border = np.maximum(ax, ay) > 0.78
    red = np.where(border, 0, np.where((ay < 0.14) & (ax < 0.5), 2, 1))
    arrow = ((ax < 0.12) & (y < 0.3)) | ((y >= 0.2) & (ax < (0.75 - y) * 0.9))
    blue = np.where(arrow | (np.maximum(ax, ay) > 0.9), 1, 0)
    yellow = np.where((ax + ay < 0.55) & (ax + ay > 0.3) | (np.maximum(ax, ay) > 0.9), 2, 0)
    which = np.select([pattern == 0, pattern == 1], [red, blue], yellow)
    white, black = np.float32([0.9, 0.9, 0.88]), np.float32([0.05, 0.05, 0.05])
    palette = np.stack([attrs.colour[surf.prim], np.broadcast_to(white, (len(x), 3)),
                        np.broadcast_to(black, (len(x), 3))], axis=1)
    return palette[np.arange(len(x)), which], None, None


def _trunk(surf, attrs, ctx):
    n = noise(ctx, surf.s, surf.z * 0.15, 0.01, attrs.key[surf.prim])
    bark = 0.65 + 0.35 * smoothstep(-1.2, 1.2, n[:, 0] + 0.5 * n[:, 3])
    return attrs.colour[surf.prim] * bark[:, None], None, None


def _crown(surf, attrs, ctx):
    """Leaves: clumps from coarse noise, speckle from fine noise; the top of the crown faces the sky."""
    key = attrs.label[surf.prim]
    n1 = noise(ctx, surf.s, surf.z, 0.025, key)
    n2 = noise(ctx, surf.s, surf.z, 0.11, key + 3)
    clump = smoothstep(-0.9, 0.9, n2[:, 1] + 0.6 * n1[:, 0])
    speck = 1.0 + 0.25 * detail(0.05, surf.fp) * n1[:, 3]
    albedo = attrs.colour[surf.prim] * ((0.35 + 0.95 * clump) * speck)[:, None]
    nz = np.clip((surf.z - param(attrs, surf, 8)) / param(attrs, surf, 9), -1.0, 1.0)
    return albedo, None, 0.8 * nz


def _hedge(surf, attrs, ctx):
    """Clipped hedges: leaf texture as on crowns; the top edge catches the sky."""
    key = attrs.key[surf.prim]
    n1 = noise(ctx, surf.s, surf.z, 0.02, key)
    n2 = noise(ctx, surf.s, surf.z, 0.08, key + 3)
    clump = smoothstep(-1.0, 1.0, n2[:, 1] + 0.7 * n1[:, 0])
    albedo = attrs.colour[surf.prim] * (0.4 + 0.9 * clump)[:, None]
    top = param(attrs, surf, 8)
    return albedo, None, np.clip((surf.z - top + 0.25) * 3.0, 0.0, 0.9)


def _car_body(surf, attrs, ctx):
    """Car bodies: paint with a sky reflection, wheels on the sides, lights at the ends, a dark sill."""
    edge, length, s, z = param(attrs, surf, 0), param(attrs, surf, 9), surf.s, surf.z
    albedo = attrs.colour[surf.prim].copy()
    side = (edge == 0) | (edge == 2)
    wheel = side & (np.minimum((s - 0.8) ** 2, (s - (length - 0.8)) ** 2) + (z - 0.33) ** 2 < 0.33 ** 2)
    albedo[(z < 0.3) | wheel] = np.float32([0.04, 0.04, 0.045])
    ends = ~side & (z > 0.58) & (z < 0.74) & (np.abs(np.abs(s - length / 2) - 0.6) < 0.16)
    albedo[ends & (edge == 1)] = np.float32([0.9, 0.88, 0.8])
    albedo[ends & (edge == 3)] = np.float32([0.7, 0.05, 0.03])
    plate = ~side & (z > 0.36) & (z < 0.48) & (np.abs(s - length / 2) < 0.26)
    albedo[plate] = np.float32([0.85, 0.85, 0.8])
    glyph = plate & (np.mod(s - length / 2 + 0.22, 0.075) < 0.035) & (np.abs(z - 0.42) < 0.035)
    albedo[glyph] = np.float32([0.05, 0.05, 0.05])
    seam = side & (z > 0.3) & (np.minimum(np.abs(s - 0.36 * length), np.abs(s - 0.62 * length)) < 0.015)
    handle = side & (np.abs(z - 0.78) < 0.025) & (
        np.minimum(np.abs(s - 0.43 * length), np.abs(s - 0.69 * length)) < 0.07)
    albedo[seam | handle] *= np.float32(0.45)
    gloss = (0.12 * ctx.light.horizon_rgb).astype(np.float32) * (z > 0.5)[:, None]
    return albedo, gloss, None


def _car_glass(surf, attrs, ctx):
    """The cabin: glass reflecting the sky, with pillars at the ends and in the middle of the sides."""
    edge, top, length, s = param(attrs, surf, 0), param(attrs, surf, 8), param(attrs, surf, 9), surf.s
    side = (edge == 0) | (edge == 2)
    pillar = (s < 0.12) | (s > length - 0.12) | (side & (np.abs(s - length / 2) < 0.07)) | (surf.z > top - 0.06)
    n = noise(ctx, s, surf.z, 0.05, attrs.key[surf.prim])
    albedo = np.where(pillar[:, None], attrs.colour[surf.prim], attrs.colour2[surf.prim])
    sky = (0.6 * ctx.light.horizon_rgb + 0.4 * ctx.light.zenith_rgb).astype(np.float32)
    reflection = (0.3 * sky) * (0.7 + 0.3 * n[:, 2:3]) * (~pillar)[:, None]
    return albedo, reflection, None


def _person(surf, attrs, ctx):
    legs = surf.z < param(attrs, surf, 0)
    n = noise(ctx, surf.s, surf.z, 0.02, attrs.key[surf.prim])
    albedo = np.where(legs[:, None], attrs.colour2[surf.prim], attrs.colour[surf.prim])
    return albedo * (1.0 + 0.12 * n[:, 0])[:, None], None, None


def _head(surf, attrs, ctx):
    nz = np.clip((surf.z - param(attrs, surf, 8)) / param(attrs, surf, 9), -1.0, 1.0)
    albedo = np.where((nz > 0.3)[:, None], attrs.colour2[surf.prim], attrs.colour[surf.prim])
    return albedo, None, nz


_SHADERS = {WALL: _wall, POLE: _pole, LAMP: _lamp, SIGN: _sign, TRUNK: _trunk, CROWN: _crown,
            CAR_BODY: _car_body, CAR_GLASS: _car_glass, PERSON: _person, HEAD: _head, HEDGE: _hedge}
