"""What the landmark aligners read from detections (usable masks, their union, centroids), pixel scaling, the
base of the detection aligners (``DetectionAligner``: the guard and the regions, once), and the matching tail
shared by the region-descriptor aligners."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar

import cv2
import numpy as np

from landmarks.align.base import Alignment
from landmarks.align.matching import match_positions
from landmarks.types.detections import Detections


def has_detections(det: Detections | None) -> bool:
    """True when ``det`` holds at least one detection with a non-empty mask."""
    return det is not None and len(det) > 0 and bool(det.masks.any())


def union_mask(det: Detections | None, shape: tuple[int, int]) -> np.ndarray:
    """H x W bool union of the detection masks (all False for no detections). ``shape`` is the image's (H, W)."""
    if not has_detections(det):
        return np.zeros(shape, bool)
    if det.image_shape != tuple(shape):
        raise ValueError(f"detection masks of shape {det.image_shape} do not fit an image of shape {tuple(shape)}")
    return det.masks.any(axis=0)


def usable_regions(det: Detections) -> tuple[np.ndarray, np.ndarray]:
    """Masks (K, H, W) and centroids (K, 2) as (x, y) = mean pixel column and row of the K detections whose
    mask is non-empty (empty masks carry no position)."""
    masks = det.masks[det.masks.any(axis=(1, 2))]
    xy = np.zeros((len(masks), 2))
    for i, m in enumerate(masks):
        ys, xs = np.nonzero(m)
        xy[i] = xs.mean(), ys.mean()
    return masks, xy


class Regions:
    """One image's detections as the landmark aligners read them: the usable masks and their centroids
    (``usable_regions``, computed on first use), their union, and the number of detections."""

    def __init__(self, detections: Detections) -> None:
        self.detections = detections

    def __len__(self) -> int:
        return len(self.detections)

    @cached_property
    def _usable(self) -> tuple[np.ndarray, np.ndarray]:
        return usable_regions(self.detections)

    @property
    def masks(self) -> np.ndarray:
        """(K, H, W) bool: the non-empty masks."""
        return self._usable[0]

    @property
    def xy(self) -> np.ndarray:
        """(K, 2) centroids (x, y) of ``masks``."""
        return self._usable[1]

    def union(self, shape: tuple[int, int]) -> np.ndarray:
        """H x W bool union of the masks (``union_mask``: the masks must have the image's ``shape``)."""
        return union_mask(self.detections, shape)


@dataclass(frozen=True, kw_only=True)
class DetectionAligner:
    """Base of the aligners that read detections (T, S, SC, P, C, CH).

    ``__call__`` is undecided when the query image has no detections, or the map image has none and the aligner
    ``needs_map_detections``; otherwise it calls ``align`` with each image's ``Regions`` (the map's None where it
    has none) and ``s``, the factor from ``reference_width`` to the images' width. Subclasses are keyword-only
    dataclasses whose fields are their parameters (pixel values at ``reference_width``).
    """

    reference_width: int

    uses_detections: ClassVar[bool] = True
    needs_map_detections: ClassVar[bool] = True

    def __call__(
        self,
        map_img: np.ndarray,
        query_img: np.ndarray,
        map_det: Detections | None,
        query_det: Detections | None,
    ) -> Alignment:
        map_has = has_detections(map_det)
        if not has_detections(query_det) or (self.needs_map_detections and not map_has):
            return Alignment.undecided()
        s = scale(map_img.shape[1], self.reference_width)
        return self.align(map_img, query_img, Regions(map_det) if map_has else None, Regions(query_det), s)

    def align(
        self, map_img: np.ndarray, query_img: np.ndarray, map_r: Regions | None, query_r: Regions, s: float
    ) -> Alignment:
        """The aligner's own work, once both images passed the guard."""
        raise NotImplementedError


def gray(img: np.ndarray) -> np.ndarray:
    """H x W uint8 grayscale of an RGB (or already gray) uint8 image."""
    return cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) if img.ndim == 3 else np.ascontiguousarray(img, np.uint8)


def scale(width: int, reference_width: int) -> float:
    """Factor turning a pixel parameter given at ``reference_width`` into pixels at ``width``."""
    return width / reference_width


def align_by_descriptors(
    map_xy: np.ndarray,
    query_xy: np.ndarray,
    dist: np.ndarray,
    matcher: str,
    ratio: float,
    max_dy: float | None,
) -> Alignment:
    """Shared tail of the region-descriptor aligners (mean colour, colour histogram).

    map_xy (M, 2), query_xy (Q, 2): detection centroids; dist: (Q, M) descriptor distances. Detections are
    matched by ``matcher``, a query detection competing only among map detections within ``max_dy`` pixels
    vertically; the shift is the median horizontal centroid difference of the matches (too few for histogram
    voting). Undecided without matches.
    """
    dx = match_positions(map_xy, query_xy, dist, matcher, ratio, max_dy, dy_before_matching=True)
    if len(dx) == 0:
        return Alignment.undecided()
    return Alignment(float(np.median(dx)), len(dx), True)
