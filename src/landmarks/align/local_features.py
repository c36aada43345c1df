"""A local-feature baseline on any feature backend (``landmarks.align.features``): the backend's keypoints and
descriptors, the project's matching rules and vertical limit, and its histogram vote, exactly as the SIFT baseline
uses them (``landmarks.align.sift``). The map side is computed once at teach time."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from landmarks.align.sift import FeatureMatchVote


@dataclass(frozen=True, kw_only=True)
class LocalFeatureAligner(FeatureMatchVote):
    """``aligner(map_img, query_img) -> Alignment`` from ``backend.features``; detections are ignored.

    matcher/ratio/vertical/max_dy_px: the matching rules of ``landmarks.align.sift.match_feature_pairs``;
    bin_px/window_px: the histogram vote; min_votes: fewer votes in the winning window -> undecided. Pixel
    parameters are given at ``reference_width`` and scale with the images' width. No defaults: conf's. Matching,
    voting and the teach / repeat split are SIFT's own (``landmarks.align.sift.FeatureMatchVote``).
    """

    uses_detections = False

    backend: Any
    matcher: str
    ratio: float
    max_dy_px: float | None
    vertical: str
    bin_px: float
    window_px: float
    min_votes: int
    reference_width: int

    def __post_init__(self) -> None:
        self.check_rules()

    def features(self, img: np.ndarray, mask: np.ndarray | None = None):
        """The backend's keypoints of ``img`` (only inside ``mask`` where given)."""
        return self.backend.features(img, mask)
