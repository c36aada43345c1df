"""A local-feature baseline on any feature backend (``landmarks.align.features``): the backend's keypoints and
descriptors, the project's matching rules and vertical limit, and its histogram vote, exactly as the SIFT baseline
uses them (``landmarks.align.sift``). The map side is computed once at teach time."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from landmarks.align.base import Alignment, TeachRepeat
from landmarks.align.matching import check_matcher
from landmarks.align.regions import scale
from landmarks.align.sift import VERTICAL_MODES, match_feature_pairs
from landmarks.align.voting import histogram_vote
from landmarks.types.detections import Detections


@dataclass(frozen=True, kw_only=True)
class LocalFeatureAligner(TeachRepeat):
    """``aligner(map_img, query_img) -> Alignment`` from ``backend.features``; detections are ignored.

    matcher/ratio/vertical/max_dy_px: the matching rules of ``landmarks.align.sift.match_feature_pairs``;
    bin_px/window_px: the histogram vote; min_votes: fewer votes in the winning window -> undecided. Pixel
    parameters are given at ``reference_width`` and scale with the images' width. No defaults: conf's.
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
        check_matcher(self.matcher)
        if self.vertical not in VERTICAL_MODES:
            raise ValueError(f"vertical must be one of {VERTICAL_MODES}, got {self.vertical!r}")

    # The feature aligner's interface, as SiftAligner's: the landmark aligners that steer or mask local features
    # (fused, steered, masked_features) take either as their ``fine`` aligner.
    def features(self, img: np.ndarray, mask: np.ndarray | None = None):
        """The backend's keypoints of ``img`` (only inside ``mask`` where given)."""
        return self.backend.features(img, mask)

    def match_pairs(self, map_f, query_f, width: int) -> tuple[np.ndarray, np.ndarray]:
        """``(query_idx, map_idx)`` of the accepted matches between two feature sets of images ``width`` wide."""
        max_dy = None if self.max_dy_px is None else self.max_dy_px * scale(width, self.reference_width)
        return match_feature_pairs(map_f, query_f, self.matcher, self.ratio, max_dy, self.vertical)

    def match(self, map_f, query_f, width: int) -> np.ndarray:
        """dx = x(query) - x(map) of the accepted matches."""
        qi, mi = self.match_pairs(map_f, query_f, width)
        return query_f.xy[qi, 0].astype(np.float64) - map_f.xy[mi, 0]

    def vote(self, dx: np.ndarray, width: int, weights: np.ndarray | None = None) -> Alignment:
        """Histogram voting over dx (weighted where ``weights`` are given); undecided below ``min_votes``."""
        s = scale(width, self.reference_width)
        shift, votes = histogram_vote(dx, self.bin_px * s, self.window_px * s, weights)
        if votes == 0 or votes < self.min_votes:
            return Alignment.undecided()
        return Alignment(shift, votes, True)

    def teach(self, map_img: np.ndarray, map_det: Detections | None = None):
        """The map image's features, computed once at teach time."""
        return self.features(map_img)

    def repeat(self, taught, query_img: np.ndarray, query_det: Detections | None = None) -> Alignment:
        width = query_img.shape[1]
        return self.vote(self.match(taught, self.features(query_img), width), width)
