"""Rectification: undistort with a calibration (when a dataset has one) and resize to the working resolution.

The pipeline works at two resolutions, as the study does: masks are generated at the *working* resolution (default
640 px wide) and the network and the alignment run ``rectify.pyramid_levels`` Gaussian-pyramid levels down (the
study's one: half size, blurred, 320 px wide), through ``pyramid_down``, whose size is ``pyramid_size``. Every
ground-truth shift is scaled by the same factors, so errors are always reported in pixels at the evaluation width.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Calibration:
    """Pinhole intrinsics (3x3 camera matrix) and OpenCV distortion coefficients at the source resolution."""

    camera_matrix: tuple[tuple[float, ...], ...]
    distortion: tuple[float, ...]


def working_size(src_width: int, src_height: int, width: int, height: int | None = None) -> tuple[int, int]:
    """Target (width, height); the height keeps the source aspect ratio unless given."""
    if height is None:
        height = int(round(src_height * width / src_width))
    return int(width), int(height)


def rectify_image(img: np.ndarray, size: tuple[int, int], calibration: Calibration | None = None) -> np.ndarray:
    """Undistort (if ``calibration``) then resize ``img`` to ``size`` = (width, height) with area interpolation."""
    if calibration is not None:
        k = np.asarray(calibration.camera_matrix, np.float64)
        d = np.asarray(calibration.distortion, np.float64)
        img = cv2.undistort(img, k, d)
    if (img.shape[1], img.shape[0]) == tuple(size):
        return img
    return cv2.resize(img, size, interpolation=cv2.INTER_AREA)


def pyramid_down(img: np.ndarray, levels: int) -> np.ndarray:
    """``levels`` steps down the Gaussian pyramid (each: blur, then half size): the evaluation resolution.

    The one pyramid of the project: rectified evaluation images, the detector's training samples and inputs, the
    aligners and the navigation sensors all go through it, so they share one size (``pyramid_size``).
    """
    img = np.asarray(img)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ValueError(f"expected an H x W x 3 uint8 image, got {img.dtype} of shape {img.shape}")
    if int(levels) != levels or levels < 0:
        raise ValueError(f"pyramid levels must be an integer >= 0, got {levels!r}")
    img = np.ascontiguousarray(img)
    for _ in range(int(levels)):
        img = cv2.pyrDown(img)
    return img


def pyramid_size(width: int, height: int, levels: int) -> tuple[int, int]:
    """(width, height) of an image ``levels`` steps down the pyramid: ``cv2.pyrDown`` rounds odd sizes up."""
    for _ in range(int(levels)):
        width, height = (width + 1) // 2, (height + 1) // 2
    return int(width), int(height)


def eval_scale(src_width: int, working_width: int, levels: int = 1) -> float:
    """Factor from source pixels to evaluation pixels (working width / source width / 2**levels)."""
    return working_width / src_width / (2**levels)
