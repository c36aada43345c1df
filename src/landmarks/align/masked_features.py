"""Masked local features: a feature aligner (``fine``: SIFT, XFeat, any ``LocalFeatureAligner``) with keypoints
kept only inside the landmark detections; matching, the vertical limit and voting are ``fine``'s own, so the two
differ in nothing but where keypoints may lie. The study's F is this over SIFT (``sift_masked``, kept as
``SiftMaskedAligner`` with the baseline's settings flat in its conf; the two give the same answers,
tests/test_align_features.py)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from landmarks.align.base import Alignment, TeachRepeat
from landmarks.align.regions import has_detections, union_mask
from landmarks.types.detections import Detections


@dataclass(frozen=True, kw_only=True)
class MaskedFeatureAligner(TeachRepeat):
    """Undecided when either image has no detections (the guard of ``regions.DetectionAligner``, on the teach and
    the repeat side) or no keypoints inside them."""

    uses_detections = True

    fine: Any

    def teach(self, map_img: np.ndarray, map_det: Detections | None = None):
        """Keypoints inside the map image's detections (None without detections)."""
        if not has_detections(map_det):
            return None
        return self.fine.features(map_img, union_mask(map_det, map_img.shape[:2]))

    def repeat(self, taught, query_img: np.ndarray, query_det: Detections | None = None) -> Alignment:
        if taught is None or not has_detections(query_det):
            return Alignment.undecided()
        query_f = self.fine.features(query_img, union_mask(query_det, query_img.shape[:2]))
        width = query_img.shape[1]
        return self.fine.vote(self.fine.match(taught, query_f, width), width)
