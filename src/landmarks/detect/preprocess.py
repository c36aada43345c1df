"""The detector's preprocessing: one level down the Gaussian pyramid, for images and their instance masks.

As in the study, the network never sees the original images: every image goes one level down the Gaussian
pyramid first (``cv2.pyrDown``: a 5x5 Gaussian blur, then every second row and column), so a 640 x 320 image
becomes 320 x 160. That half-size image is the *evaluation resolution*: the detector is trained on it, the
aligners work on it, and ``Detections`` (boxes and masks) are expressed in its pixels.

Training masks are brought to the same grid by area: a half-size pixel belongs to an instance when more than
half of the original pixels under it do (for even sizes: at least 3 of its 2 x 2 block). Instances that
vanish (thinner than about two original pixels) are dropped, since an empty mask has no box to learn.

Use ``preprocess_sample`` for training pairs and ``pyramid_down`` for the images to detect on, so both
paths go through the same function.
"""

from __future__ import annotations

import cv2
import numpy as np

from landmarks.data import rectify


def half_size(height: int, width: int) -> tuple[int, int]:
    """(height, width) one pyramid level down: ``cv2.pyrDown``'s default size, rounding odd sizes up."""
    return (height + 1) // 2, (width + 1) // 2


def pyramid_down(image: np.ndarray) -> np.ndarray:
    """H x W x 3 uint8 image -> ceil(H/2) x ceil(W/2) x 3 uint8, blurred and subsampled (``cv2.pyrDown``)."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"expected an H x W x 3 uint8 image, got {image.dtype} of shape {image.shape}")
    return rectify.pyramid_down(np.ascontiguousarray(image), levels=1)


def downsample_masks(masks: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(N, H, W) bool masks -> (N, h, w) bool masks on the ``shape`` = (h, w) grid, keeping a pixel when more
    than half of its area is covered (``cv2.INTER_AREA`` of the 0/1 mask, then ``> 0.5``)."""
    masks = np.asarray(masks, dtype=bool)
    if masks.ndim != 3:
        raise ValueError(f"expected (N, H, W) masks, got shape {masks.shape}")
    h, w = shape
    out = np.zeros((len(masks), h, w), dtype=bool)
    for i, m in enumerate(masks):
        out[i] = cv2.resize(m.astype(np.float32), (w, h), interpolation=cv2.INTER_AREA) > 0.5
    return out


def preprocess_sample(image: np.ndarray, masks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A training pair at the original resolution -> the same pair at the evaluation resolution.

    image: H x W x 3 uint8. masks: (N, H, W) bool instance masks of that image (N may be 0).
    Returns (pyramid_down(image), masks downsampled by area, with the instances that vanished removed).
    """
    masks = np.asarray(masks, dtype=bool)
    if masks.shape[1:] != np.shape(image)[:2]:
        raise ValueError(f"masks of shape {masks.shape} do not match an image of shape {np.shape(image)}")
    small = pyramid_down(image)
    small_masks = downsample_masks(masks, small.shape[:2])
    keep = small_masks.any(axis=(1, 2))
    return small, small_masks[keep]
