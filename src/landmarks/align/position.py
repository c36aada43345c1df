"""Position matching (P): detections paired by a minimum-cost assignment on their centroids.

Assumes the same landmarks are detected in both images. Each map detection is paired with at most one query
detection so that the sum of centroid distances is minimal (Hungarian algorithm); pairs further apart vertically
than the limit are forbidden, because on locally planar ground a landmark moves sideways, not up or down. Too
few pairs for histogram voting, so the shift is the median of the paired horizontal differences.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from landmarks.align.base import Alignment
from landmarks.align.regions import has_detections, scale, usable_regions
from landmarks.detect.detections import Detections


class PositionAligner:
    """P aligner. max_dy_px: vertical limit at ``reference_width`` (scaled with the image width).
    ``votes`` of the result: the number of pairs used."""

    uses_detections = True

    def __init__(self, max_dy_px: float = 30.0, reference_width: int = 320) -> None:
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
        _, map_xy = usable_regions(map_det)
        _, query_xy = usable_regions(query_det)
        dx = query_xy[None, :, 0] - map_xy[:, None, 0]
        dy = query_xy[None, :, 1] - map_xy[:, None, 1]
        cost = np.hypot(dx, dy)
        forbidden = np.abs(dy) > self.max_dy_px * scale(map_img.shape[1], self.reference_width)
        # A forbidden pair gets a cost larger than any allowed assignment can total, so the solver uses it only
        # where nothing else is left; such pairs are dropped afterwards.
        big = 1.0 + cost[~forbidden].sum() if (~forbidden).any() else 1.0
        rows, cols = linear_sum_assignment(np.where(forbidden, big, cost))
        ok = ~forbidden[rows, cols]
        if not ok.any():
            return Alignment.undecided()
        return Alignment(float(np.median(dx[rows[ok], cols[ok]])), int(ok.sum()), True)
