"""Reading and writing images with clear errors.

Every reader raises :class:`~landmarks.data.records.DataError` with a one-line message that names the file, never
a bare OpenCV traceback. Images are returned as H x W x 3 uint8 RGB. A grayscale file is accepted and replicated to
three channels, an alpha channel is dropped, and the EXIF orientation of a JPEG (or PNG) is applied (documented
behaviours, not errors).
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from landmarks.data.records import DataError


def read_rgb(path: str | os.PathLike) -> np.ndarray:
    """Read an image file as RGB uint8; raise DataError naming the file if it is missing, empty or corrupt."""
    path = Path(path)
    try:
        data = np.fromfile(path, dtype=np.uint8)
    except OSError as exc:
        raise DataError(f"{path}: cannot read image ({exc.strerror or exc})") from None
    if data.size == 0:
        raise DataError(f"{path}: empty image file (0 bytes)")
    # IMREAD_COLOR (not UNCHANGED) applies the EXIF orientation (a phone's or a camera's "rotated" flag), replicates
    # a grayscale image to three channels and drops alpha; ANYDEPTH keeps 16 bits for the scaling below.
    img = cv2.imdecode(data, cv2.IMREAD_COLOR | cv2.IMREAD_ANYDEPTH)
    if img is None or img.size == 0:
        raise DataError(f"{path}: unreadable or truncated image")
    if img.dtype != np.uint8:
        # 16-bit sources are scaled down rather than clipped so that contrast survives.
        img = (img.astype(np.float32) * (255.0 / max(float(img.max()), 1.0))).astype(np.uint8)
    if img.ndim == 2:
        return np.repeat(img[:, :, None], 3, axis=2)
    return np.ascontiguousarray(img[:, :, ::-1])


def encode_png(img: np.ndarray) -> bytes:
    """PNG bytes of an RGB (H x W x 3) or single-channel (H x W, uint8 or uint16) image."""
    arr = img[:, :, ::-1] if img.ndim == 3 else img
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(arr))
    if not ok:
        raise DataError("PNG encoding failed")
    return buf.tobytes()


def read_label_png(path: str | os.PathLike) -> np.ndarray:
    """Read a 16-bit label PNG (as the rectify stage writes them) as int32."""
    path = Path(path)
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise DataError(f"{path}: unreadable or truncated label image")
    return img.astype(np.int32)
