"""Reading and writing images with clear errors.

Every reader raises :class:`~landmarks.data.records.DataError` with a one-line message that names the file, never
a bare OpenCV traceback. Images are returned as H x W x 3 uint8 RGB. A grayscale file is accepted and replicated to
three channels, an alpha channel is dropped, and the EXIF orientation of a JPEG (or PNG) is applied (documented
behaviours, not errors).

Samples wider than 8 bits are mapped by their format's range, never by the image's own maximum (one hot pixel must
not darken a whole image): unsigned 16-bit by 255/65535 (v / 257, rounded); signed integers with negatives clipped
to 0, then by 255 over the type's largest value; floats as intensities in [0, 1], clipped. The last two are not what
a camera writes, so each such file raises a :class:`SampleFormatWarning` naming it and the rule applied.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import cv2
import numpy as np

from landmarks.data.records import DataError


def read_rgb(path: str | os.PathLike) -> np.ndarray:
    """Read an image file as RGB uint8; raise DataError naming the file if it is missing, empty or corrupt."""
    return decode_rgb(read_image_bytes(path), path)


def read_image_bytes(path: str | os.PathLike) -> bytes:
    """An image file's bytes; DataError naming the file if it is missing, unreadable or empty."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DataError(f"{path}: cannot read image ({exc.strerror or exc})") from None
    if not data:
        raise DataError(f"{path}: empty image file (0 bytes)")
    return data


def decode_rgb(encoded: bytes, path: str | os.PathLike = "<image>") -> np.ndarray:
    """An encoded image (``path`` names it in errors and warnings) as RGB uint8 (see :func:`read_rgb`)."""
    data = np.frombuffer(encoded, dtype=np.uint8)
    # IMREAD_COLOR (not UNCHANGED) applies the EXIF orientation (a phone's or a camera's "rotated" flag), replicates
    # a grayscale image to three channels and drops alpha; ANYDEPTH keeps 16 bits for the scaling below.
    img = cv2.imdecode(data, cv2.IMREAD_COLOR | cv2.IMREAD_ANYDEPTH)
    if img is None or img.size == 0:
        raise DataError(f"{path}: unreadable or truncated image")
    img = to_uint8(img, path)
    if img.ndim == 2:
        return np.repeat(img[:, :, None], 3, axis=2)
    return np.ascontiguousarray(img[:, :, ::-1])


class SampleFormatWarning(UserWarning):
    """An image whose samples are signed or floating point, mapped to 8 bits by the documented rule."""


def to_uint8(img: np.ndarray, source: str | os.PathLike = "<image>") -> np.ndarray:
    """Samples of any depth OpenCV decodes as uint8, by the format's range (see the module docstring); ``source``
    names the file in the warning for signed and floating-point samples."""
    if img.dtype == np.uint8:
        return img
    if img.dtype == np.uint16:
        return ((img.astype(np.uint32) + 128) // 257).astype(np.uint8)  # round(v / 257): 65535 -> 255 exactly
    if np.issubdtype(img.dtype, np.signedinteger):
        top = float(np.iinfo(img.dtype).max)
        warnings.warn(f"{source}: signed {img.dtype} samples, negatives clipped to 0 and [0, {top:.0f}] mapped to "
                      "[0, 255]", SampleFormatWarning, stacklevel=2)
        return np.rint(np.clip(img.astype(np.float64), 0, None) * (255.0 / top)).astype(np.uint8)
    if np.issubdtype(img.dtype, np.floating):
        warnings.warn(f"{source}: {img.dtype} samples, read as intensities in [0, 1] (clipped) and mapped to "
                      "[0, 255]", SampleFormatWarning, stacklevel=2)
        return np.rint(np.clip(np.nan_to_num(img.astype(np.float64), nan=0.0), 0.0, 1.0) * 255.0).astype(np.uint8)
    raise DataError(f"{source}: image samples of type {img.dtype} are not supported")


def encode_png(img: np.ndarray) -> bytes:
    """PNG bytes of an RGB (H x W x 3) or single-channel (H x W, uint8 or uint16) image."""
    arr = img[:, :, ::-1] if img.ndim == 3 else img
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(arr))
    if not ok:
        raise DataError("PNG encoding failed")
    return buf.tobytes()


def read_label_png(path: str | os.PathLike) -> np.ndarray:
    """Read a 16-bit label PNG (as the rectify stage writes them) as int32."""
    return decode_label_png(read_image_bytes(path), path)


def decode_label_png(encoded: bytes, path: str | os.PathLike = "<labels>") -> np.ndarray:
    """An encoded 16-bit label PNG (``path`` names it in errors) as int32."""
    img = cv2.imdecode(np.frombuffer(encoded, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise DataError(f"{path}: unreadable or truncated label image")
    return img.astype(np.int32)
