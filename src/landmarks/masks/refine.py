"""Turning a rough binary mask into instance masks, shared by all methods; and merging masks of several jobs.

The chain (``Refinement``) follows the study's Autodidact steps 4-6: morphological closing then opening with a
circular element, connected components, an area filter, and GrabCut on each kept component.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from typing import Iterable

import cv2
import numpy as np
import pandas as pd

from landmarks.masks.base import MaskResult, empty_masks, scale_area, scale_length


def disk(radius: float) -> np.ndarray | None:
    """A circular structuring element of the given radius (rounded to whole pixels); None below half a pixel."""
    r = int(round(radius))
    if r < 1:
        return None
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))


def close_open(mask: np.ndarray, radius: float) -> np.ndarray:
    """Morphological closing then opening of a bool mask with a disk of ``radius`` pixels.

    Closing first joins the scattered pixels a colour back-projection gives into compact regions; opening then
    removes what stays thin or isolated. A radius below 0.5 returns the mask unchanged.
    """
    kernel = disk(radius)
    if kernel is None:
        return mask.astype(bool)
    m = mask.astype(np.uint8)
    m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, kernel)
    m = cv2.morphologyEx(m, cv2.MORPH_OPEN, kernel)
    return m.astype(bool)


def components(mask: np.ndarray, min_area: float = 0.0, max_area: float | None = None) -> list[np.ndarray]:
    """The 8-connected components of a bool mask with ``min_area < area <= max_area``, in label (scan) order."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    areas = stats[:, cv2.CC_STAT_AREA]
    keep = [i for i in range(1, n) if areas[i] > min_area and (max_area is None or areas[i] <= max_area)]
    return [labels == i for i in keep]


def grabcut(
    image: np.ndarray,
    mask: np.ndarray,
    band: int,
    iterations: int = 3,
    allowed: np.ndarray | None = None,
    seed: int = 0,
) -> np.ndarray:
    """Refine one object mask with GrabCut.

    The mask is probable foreground, a band of ``band`` pixels around it probable background, the rest definite
    background (as are pixels outside ``allowed``, so the result never leaves that region). GrabCut runs on a
    crop: the bounding box of mask and band, grown by another ``band`` pixels of definite background. The
    colour models then describe the object's surroundings, and the cost follows the object's size, not the
    image's.

    Parameters
    ----------
    image : (H, W, 3) uint8 ndarray
        RGB image (GrabCut only needs a consistent channel order).
    mask : (H, W) bool ndarray
    band : int
        Width in pixels of the probable-background band, at least 1.
    iterations : int
    allowed : (H, W) bool ndarray, optional
        Where the refined mask may lie; everywhere when None.
    seed : int
        Seed of OpenCV's RNG (GrabCut initialises its colour models with k-means), for repeatable output.

    Returns
    -------
    (H, W) bool ndarray
        The refined mask; the input mask when GrabCut fails (too few pixels to fit its models) or empties it.
    """
    mask = mask.astype(bool)
    if not mask.any():
        return mask
    band = max(1, int(band))
    grown = cv2.dilate(mask.astype(np.uint8), disk(band))
    ys, xs = np.nonzero(grown)
    h, w = mask.shape
    y0, y1 = max(0, ys.min() - band), min(h, ys.max() + 1 + band)
    x0, x1 = max(0, xs.min() - band), min(w, xs.max() + 1 + band)

    gc = np.full((y1 - y0, x1 - x0), cv2.GC_BGD, np.uint8)
    gc[grown[y0:y1, x0:x1] > 0] = cv2.GC_PR_BGD
    gc[mask[y0:y1, x0:x1]] = cv2.GC_PR_FGD
    if allowed is not None:
        gc[~allowed[y0:y1, x0:x1]] = cv2.GC_BGD
    crop = np.ascontiguousarray(image[y0:y1, x0:x1, :3], dtype=np.uint8)
    bgd, fgd = np.zeros((1, 65), np.float64), np.zeros((1, 65), np.float64)
    cv2.setRNGSeed(seed)
    try:
        cv2.grabCut(crop, gc, None, bgd, fgd, max(1, int(iterations)), cv2.GC_INIT_WITH_MASK)
    except cv2.error:
        # Raised when either class has too few pixels to fit its Gaussian mixture (e.g. a mask covering the crop).
        return mask
    fg = (gc == cv2.GC_FGD) | (gc == cv2.GC_PR_FGD)
    if not fg.any():
        return mask
    out = np.zeros_like(mask)
    out[y0:y1, x0:x1] = fg
    return out


@dataclass(frozen=True)
class Refinement:
    """Rough mask -> instance masks: closing + opening, connected components, area filter, GrabCut.

    Pixel parameters are at 640 x 320 and scale with the image: lengths by ``width / 640``, areas by
    ``(height * width) / (640 * 320)``. Every mask method takes one as its ``refine`` (conf/method/refine/
    default.yaml, which the methods' files pull in and override key by key; the defaults here equal that file's,
    tested so).

    Parameters
    ----------
    radius : float
        Radius of the circular structuring element (study: 6.4). 0 disables the morphology.
    min_area : float
        Components must be larger than this (study: 1500 px).
    max_area_fraction : float or None
        Drop components larger than this fraction of the allowed region (the whole image when no region is
        given). Not in the study; None disables it.
    grabcut_iterations : int
        GrabCut iterations; 0 disables GrabCut.
    grabcut_band : float
        Width of GrabCut's probable-background band around each component.
    seed : int
        Seed of GrabCut's k-means initialisation.
    """

    radius: float = 6.4
    min_area: float = 1500.0
    max_area_fraction: float | None = None
    grabcut_iterations: int = 3
    grabcut_band: float = 10.0
    seed: int = 0

    def __call__(self, image: np.ndarray, mask: np.ndarray, allowed: np.ndarray | None = None) -> np.ndarray:
        """Instance masks of ``image`` from the rough bool ``mask``.

        Parameters
        ----------
        image : (H, W, 3) uint8 ndarray
        mask : (H, W) bool ndarray
        allowed : (H, W) bool ndarray, optional
            Region the masks must stay in (e.g. the upper part of the image); ``mask`` is cut to it first.

        Returns
        -------
        (N, H, W) bool ndarray
            One mask per kept component, in component scan order; N may be 0.
        """
        h, w = mask.shape
        mask = mask.astype(bool) if allowed is None else (mask.astype(bool) & allowed)
        mask = close_open(mask, scale_length(self.radius, w))
        if allowed is not None:
            mask &= allowed  # closing may bridge across the region's edge
        region = h * w if allowed is None else int(allowed.sum())
        max_area = None if self.max_area_fraction is None else self.max_area_fraction * region
        parts = components(mask, scale_area(self.min_area, h, w), max_area)
        if self.grabcut_iterations > 0:
            band = max(1, int(round(scale_length(self.grabcut_band, w))))
            parts = [grabcut(image, p, band, self.grabcut_iterations, allowed, self.seed) for p in parts]
        return np.stack(parts) if parts else empty_masks(h, w)


def iou(mask: np.ndarray, others: np.ndarray) -> np.ndarray:
    """IoU of one (H, W) bool mask with each of (K, H, W) bool masks; (K,) float (0 where both are empty)."""
    if len(others) == 0:
        return np.zeros(0)
    flat, many = mask.reshape(-1), others.reshape(len(others), -1)
    inter = np.count_nonzero(many & flat, axis=1)
    union = np.count_nonzero(many | flat, axis=1)
    return np.where(union > 0, inter / np.maximum(union, 1), 0.0)


def deduplicate(masks: np.ndarray, iou_threshold: float = 0.8, merge: bool = False) -> np.ndarray:
    """Drop (or merge) near-duplicate instance masks.

    Masks are visited from the largest to the smallest (ties keep input order). A mask whose IoU with an
    already kept mask is at least ``iou_threshold`` is dropped, or, with ``merge``, OR-ed into the kept mask it
    overlaps most. Empty masks are dropped.

    Parameters
    ----------
    masks : (N, H, W) bool ndarray
    iou_threshold : float
    merge : bool

    Returns
    -------
    (M, H, W) bool ndarray
        The kept masks, largest first, M <= N.
    """
    masks = np.asarray(masks, dtype=bool)
    areas = masks.reshape(len(masks), -1).sum(axis=1) if len(masks) else np.zeros(0, np.int64)
    kept: list[np.ndarray] = []
    for i in np.argsort(-areas, kind="stable"):
        if areas[i] == 0:
            continue
        overlaps = iou(masks[i], np.stack(kept)) if kept else np.zeros(0)
        if len(overlaps) and overlaps.max() >= iou_threshold:
            if merge:
                j = int(np.argmax(overlaps))
                kept[j] = kept[j] | masks[i]
            continue
        kept.append(masks[i].copy())
    return np.stack(kept) if kept else np.zeros((0,) + masks.shape[1:], bool)


def combine_results(
    results: Iterable[MaskResult], iou_threshold: float = 0.8, merge: bool = False
) -> tuple[dict[str, np.ndarray], pd.DataFrame | None]:
    """Merge the results of many jobs.

    An image targeted by several jobs gets all their masks, passed through ``deduplicate``.

    Returns
    -------
    masks : dict
        image_id -> (N, H, W) bool.
    table : DataFrame or None
        The jobs' tables concatenated (None when no job returned one).
    """
    collected: dict[str, list[np.ndarray]] = defaultdict(list)
    tables = []
    for res in results:
        for image_id, m in res.masks.items():
            collected[image_id].append(np.asarray(m, dtype=bool))
        if res.table is not None:
            tables.append(res.table)
    masks = {}
    for image_id, parts in collected.items():
        stacked = np.concatenate(parts, axis=0)
        masks[image_id] = deduplicate(stacked, iou_threshold, merge) if len(parts) > 1 else stacked
    table = pd.concat(tables, ignore_index=True) if tables else None
    return masks, table
