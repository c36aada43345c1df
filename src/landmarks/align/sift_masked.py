"""Masked SIFT (F): the SIFT baseline with keypoints detected only inside the landmark detections.

Keypoints (contrast threshold 0, as in the study) are detected only where the union of an image's detection masks
is set; matching, the vertical limit and histogram voting are the baseline's own (``SiftAligner``), so the two
differ in nothing but where keypoints may lie. Descriptors still see each keypoint's neighbourhood, also outside
the masks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from landmarks.align.base import Alignment
from landmarks.align.regions import has_detections, union_mask
from landmarks.align.sift import SiftAligner, SiftFeatures
from landmarks.types.detections import Detections


@dataclass(frozen=True, kw_only=True)
class SiftMaskedAligner(SiftAligner):
    """F aligner; fields as ``SiftAligner`` (conf: the baseline's, inherited). Undecided when either image has no detections or no
    keypoints inside them (the guard of ``regions.DetectionAligner``, here on the teach and the repeat side)."""

    uses_detections = True

    def teach(self, map_img: np.ndarray, map_det: Detections | None = None) -> SiftFeatures | None:
        """Keypoints inside the map image's detections (None without detections)."""
        if not has_detections(map_det):
            return None
        return self.features(map_img, union_mask(map_det, map_img.shape[:2]))

    def repeat(self, taught: SiftFeatures | None, query_img: np.ndarray,
               query_det: Detections | None = None) -> Alignment:
        if taught is None or not has_detections(query_det):
            return Alignment.undecided()
        query_f = self.features(query_img, union_mask(query_det, query_img.shape[:2]))
        width = query_img.shape[1]
        return self.vote(self.match(taught, query_f, width), width)
