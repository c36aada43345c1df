"""Mean colour descriptor (C): each detection is described by the mean RGB colour of its masked pixels.

Detections are matched on these 3-vectors (Euclidean distance) with cross-check or Lowe's ratio test, a query
detection only competing among map detections within the vertical limit; the shift is the median horizontal
difference of the matched centroids.
"""

from __future__ import annotations

import numpy as np

from landmarks.align.base import Alignment
from landmarks.align.matching import check_matcher, euclidean_distances
from landmarks.align.regions import align_by_descriptors, has_detections, scale, usable_regions
from landmarks.detect.detections import Detections


def mean_colours(img: np.ndarray, masks: np.ndarray) -> np.ndarray:
    """(K, 3) float64 mean RGB of the pixels of each of the K non-empty (H, W) masks."""
    return np.array([img[m].mean(axis=0) for m in masks], np.float64).reshape(len(masks), -1)


class MeanColourAligner:
    """C aligner. matcher: ``"mutual"`` (cross-check), ``"ratio"`` or ``"nn"``; ratio: Lowe's ratio.
    max_dy_px: vertical limit at ``reference_width``. ``votes`` of the result: the number of matches."""

    uses_detections = True

    def __init__(
        self, matcher: str = "mutual", ratio: float = 0.8, max_dy_px: float = 30.0, reference_width: int = 320
    ) -> None:
        check_matcher(matcher)
        self.matcher = matcher
        self.ratio = ratio
        self.max_dy_px = max_dy_px
        self.reference_width = reference_width

    def __call__(
        self,
        map_img: np.ndarray,
        query_img: np.ndarray,
        map_det: Detections | None,
        query_det: Detections | None,
    ) -> Alignment:
        if not (has_detections(map_det) and has_detections(query_det)):
            return Alignment.undecided()
        map_masks, map_xy = usable_regions(map_det)
        query_masks, query_xy = usable_regions(query_det)
        dist = euclidean_distances(mean_colours(query_img, query_masks), mean_colours(map_img, map_masks))
        return align_by_descriptors(
            map_xy,
            query_xy,
            dist,
            self.matcher,
            self.ratio,
            self.max_dy_px * scale(map_img.shape[1], self.reference_width),
        )
