"""The detector's preprocessing: training pairs brought down the Gaussian pyramid to the evaluation resolution.

As in the study, the network never sees the working-resolution images: every image goes ``levels`` steps down the
Gaussian pyramid first (``landmarks.data.rectify.pyramid_down``; the study's one level turns a 640 x 320 image into
320 x 160). That image is the *evaluation resolution*: the detector is trained on it, detects on it
(``Rectified.eval_image``), the aligners work on it, and ``Detections`` (boxes and masks) are in its pixels. The
levels are the rectified artifact's ``meta["pyramid_levels"]``, so training and evaluation cannot disagree.

Training masks are brought to the same grid by area: an evaluation pixel belongs to an instance when more than
half of the working pixels under it do (one level, even sizes: at least 3 of its 2 x 2 block). Instances that
vanish (thinner than about two working pixels a level) are dropped, since an empty mask has no box to learn.
"""

from __future__ import annotations

import cv2
import numpy as np

from landmarks.data.rectify import pyramid_down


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


def preprocess_sample(image: np.ndarray, masks: np.ndarray, levels: int) -> tuple[np.ndarray, np.ndarray]:
    """A training pair at the working resolution -> the same pair ``levels`` pyramid steps down.

    image: H x W x 3 uint8. masks: (N, H, W) bool instance masks of that image (N may be 0).
    Returns (pyramid_down(image, levels), masks downsampled by area, with the instances that vanished removed).
    """
    masks = np.asarray(masks, dtype=bool)
    if masks.shape[1:] != np.shape(image)[:2]:
        raise ValueError(f"masks of shape {masks.shape} do not match an image of shape {np.shape(image)}")
    small = pyramid_down(image, levels)
    small_masks = downsample_masks(masks, small.shape[:2])
    keep = small_masks.any(axis=(1, 2))
    return small, small_masks[keep]
