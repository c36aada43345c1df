"""Mean colour descriptor (C): each detection is described by the mean RGB colour of its masked pixels.

Detections are matched on these 3-vectors (Euclidean distance) with cross-check or Lowe's ratio test, a query
detection only competing among map detections within the vertical limit; the shift is the median horizontal
difference of the matched centroids.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from landmarks.align.base import Alignment
from landmarks.align.matching import check_matcher, euclidean_distances
from landmarks.align.regions import DetectionAligner, Regions, align_by_descriptors


def mean_colours(img: np.ndarray, masks: np.ndarray) -> np.ndarray:
    """(K, 3) float64 mean RGB of the pixels of each of the K non-empty (H, W) masks."""
    return np.array([img[m].mean(axis=0) for m in masks], np.float64).reshape(len(masks), -1)


@dataclass(frozen=True, kw_only=True)
class MeanColourAligner(DetectionAligner):
    """C aligner. matcher: ``"mutual"`` (cross-check), ``"ratio"`` or ``"nn"``; ratio: Lowe's ratio.
    max_dy_px: vertical limit at ``reference_width``. ``votes`` of the result: the number of matches."""

    matcher: str = "mutual"
    ratio: float = 0.8
    max_dy_px: float = 30.0

    def __post_init__(self) -> None:
        check_matcher(self.matcher)

    def align(
        self, map_img: np.ndarray, query_img: np.ndarray, map_r: Regions, query_r: Regions, s: float
    ) -> Alignment:
        dist = euclidean_distances(mean_colours(query_img, query_r.masks), mean_colours(map_img, map_r.masks))
        return align_by_descriptors(map_r.xy, query_r.xy, dist, self.matcher, self.ratio, self.max_dy_px * s)
