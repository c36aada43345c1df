"""Deterministic randomness for the synthetic world: integer hashing, a random lattice and a periodic noise tile.

Everything random that must be the same whenever it is rendered (which car is parked where, brick colours,
which windows are lit) is a function of integers, never a draw from a stateful generator, so that any pixel can
be rendered alone, at any pose, in any order, in any process: ``hash_u32`` for a few values per object,
``lattice`` (a lookup in a random table the world draws once from its seed) for per-pixel cells, and the noise
tile (also drawn once) for continuous textures.
"""

from __future__ import annotations

import cv2
import numpy as np

_ROW = 1024  # cv2.remap needs 2-D maps no wider than SHRT_MAX; 1-D samples are folded into rows of this width


def hash_u32(*keys) -> np.ndarray:
    """A 32-bit hash of integer keys (scalars or arrays, broadcast together), as a uint32 array.

    Negative keys are fine (taken modulo 2**32). The same keys always give the same hash, on every machine.
    """
    arrays = [np.asarray(k) for k in keys]
    shape = np.broadcast_shapes(*(a.shape for a in arrays))
    # Work on >= 1-d arrays: numpy warns about overflow in 0-d scalar arithmetic but wraps silently in arrays.
    h = np.full(shape if shape else (1,), 0x9E3779B9, dtype=np.uint32)
    for a in arrays:
        k = (np.broadcast_to(a, shape if shape else (1,)).astype(np.int64) & 0xFFFFFFFF).astype(np.uint32)
        h = _fmix32((h ^ k) * np.uint32(0x01000193) + np.uint32(0x7F4A7C15))
    return h if shape else h.reshape(())


def hash_unit(*keys) -> np.ndarray:
    """``hash_u32`` mapped to floats in [0, 1)."""
    return hash_u32(*keys).astype(np.float64) * (1.0 / 4294967296.0)


def _fmix32(h: np.ndarray) -> np.ndarray:
    """MurmurHash3's finaliser: every input bit affects every output bit."""
    h = h ^ (h >> np.uint32(16))
    h = h * np.uint32(0x85EBCA6B)
    h = h ^ (h >> np.uint32(13))
    h = h * np.uint32(0xC2B2AE35)
    return h ^ (h >> np.uint32(16))


NOISE_ZERO, NOISE_SCALE = 128.0, 36.0  # a uint8 noise tile stores 128 + 36 x value (clipped at +-3.5 std)


def lattice_table(rng: np.random.Generator, size: int = 256) -> np.ndarray:
    """A (size, size) float32 table of uniform random numbers in [0, 1), for ``lattice``."""
    return rng.random((size, size), dtype=np.float32)


def lattice(table: np.ndarray, i, j, k=0, m=0) -> np.ndarray:
    """A random number in [0, 1) per integer lattice cell (i, j) of a surface with keys k and m (int arrays).

    A lookup in a random table, much cheaper per pixel than ``hash_u32``; it repeats only after ``size`` cells
    in i or j (256 bricks, tiles or windows), which nobody notices.
    """
    size = table.shape[0]
    r = (np.asarray(i, np.int64) + 151 * np.asarray(k, np.int64) + 59 * np.asarray(m, np.int64)) & (size - 1)
    c = (np.asarray(j, np.int64) + 37 * np.asarray(k, np.int64) + 211 * np.asarray(m, np.int64)) & (size - 1)
    return table[r, c]


def noise_tile(rng: np.random.Generator, size: int = 256, exponents=(0.8, 1.6, 2.6, 0.2)) -> np.ndarray:
    """A periodic (tileable) noise texture, uint8 of shape (size, size, channels); decode with ``decode``.

    Channel c is white noise filtered in the Fourier domain to a 1/f**exponents[c] power spectrum (zero mean,
    unit std), so it is periodic by construction: small exponents give fine grit, large ones smooth blobs.
    Materials sample it at their own scale. It is stored as uint8 because sampling a small tile is faster.
    """
    f = np.fft.fftfreq(size)
    radius = np.hypot(f[:, None], f[None, :])
    radius[0, 0] = 1.0  # avoid 0**-x; the DC term is removed below anyway
    channels = []
    for e in exponents:
        spectrum = np.fft.fft2(rng.standard_normal((size, size))) * radius ** (-e / 2.0)
        spectrum[0, 0] = 0.0
        c = np.fft.ifft2(spectrum).real
        channels.append((c - c.mean()) / c.std())
    values = np.stack(channels, axis=-1) * NOISE_SCALE + NOISE_ZERO
    return np.clip(np.round(values), 0, 255).astype(np.uint8)


def decode(samples: np.ndarray) -> np.ndarray:
    """uint8 tile samples -> float32 noise values (zero mean, unit std)."""
    out = samples.astype(np.float32)
    out -= np.float32(NOISE_ZERO)
    out *= np.float32(1.0 / NOISE_SCALE)
    return out


def sample(tile: np.ndarray, u: np.ndarray, v: np.ndarray, wrap: bool = True, border: float = 0.0) -> np.ndarray:
    """Bilinearly sample ``tile`` (rows, cols[, channels]) at texel coordinates (u = column, v = row).

    u, v: 1-D float arrays of the same length. With ``wrap`` the tile repeats; keep |u|, |v| below ~1e6 (float32
    coordinates; reduce large offsets modulo the tile size first). Without ``wrap``, samples outside the tile
    read ``border``. Returns (n, channels) of the tile's dtype.
    """
    n = len(u)
    tile = tile if tile.ndim == 3 else tile[:, :, None]
    size_v, size_u, channels = tile.shape
    if n == 0:
        return np.zeros((0, channels), tile.dtype)
    rows = -(-n // _ROW)
    mu = np.full(rows * _ROW, -4.0, np.float32)
    mv = np.full(rows * _ROW, -4.0, np.float32)
    mu[:n], mv[:n] = u, v
    if wrap:
        # Fold into the tile ourselves: remap's per-pixel border handling is ~3x slower than an in-range lookup.
        for m, size in ((mu, size_u), (mv, size_v)):
            m -= np.floor(m * np.float32(1.0 / size)) * np.float32(size)
    mode = cv2.BORDER_WRAP if wrap else cv2.BORDER_CONSTANT
    out = cv2.remap(tile if channels > 1 else tile[:, :, 0], mu.reshape(rows, _ROW), mv.reshape(rows, _ROW),
                    cv2.INTER_LINEAR, borderMode=mode, borderValue=border)
    return out.reshape(rows * _ROW, channels)[:n]


def smoothstep(e0: float, e1: float, x):
    """0 below e0, 1 above e1, a smooth cubic in between (works on scalars and arrays)."""
    t = np.clip((np.asarray(x) - e0) / (e1 - e0), 0.0, 1.0)  # keeps float32 arrays float32
    return t * t * (3.0 - 2.0 * t)
