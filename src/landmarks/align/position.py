"""Position matching (P): detections paired by a minimum-cost assignment on their centroids.

Assumes the same landmarks are detected in both images. Each map detection is paired with at most one query
detection so that the sum of centroid distances is minimal (Hungarian algorithm); pairs further apart vertically
than the limit are forbidden, because on locally planar ground a landmark moves sideways, not up or down. Too
few pairs for histogram voting, so the shift is the median of the paired horizontal differences.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from landmarks.align.base import Alignment
from landmarks.align.regions import DetectionAligner, Regions


@dataclass(frozen=True, kw_only=True)
class PositionAligner(DetectionAligner):
    """P aligner. max_dy_px: vertical limit at ``reference_width`` (scaled with the image width).
    ``votes`` of the result: the number of pairs used."""

    max_dy_px: float = 30.0

    def align(
        self, map_img: np.ndarray, query_img: np.ndarray, map_r: Regions, query_r: Regions, s: float
    ) -> Alignment:
        map_xy, query_xy = map_r.xy, query_r.xy
        dx = query_xy[None, :, 0] - map_xy[:, None, 0]
        dy = query_xy[None, :, 1] - map_xy[:, None, 1]
        cost = np.hypot(dx, dy)
        forbidden = np.abs(dy) > self.max_dy_px * s
        # A forbidden pair gets a cost larger than any allowed assignment can total, so the solver uses it only
        # where nothing else is left; such pairs are dropped afterwards.
        big = 1.0 + cost[~forbidden].sum() if (~forbidden).any() else 1.0
        rows, cols = linear_sum_assignment(np.where(forbidden, big, cost))
        ok = ~forbidden[rows, cols]
        if not ok.any():
            return Alignment.undecided()
        return Alignment(float(np.median(dx[rows[ok], cols[ok]])), int(ok.sum()), True)
