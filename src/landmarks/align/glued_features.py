"""A local-feature baseline whose matches a learned matcher makes (LightGlue, ``landmarks.align.features.lightglue``)
over a learned backend (ALIKED, DISK, XFeat): the matcher's matches, then the project's vertical limit and histogram
vote, exactly as the SIFT baseline applies them after matching (``vertical="filter"``). The map side's features are
computed once at teach time; the matcher runs on every pair, since it attends to both sides at once."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from landmarks.align.features.network import SizedFeatures
from landmarks.align.regions import scale
from landmarks.align.sift import FeatureMatchVote


@dataclass(frozen=True, kw_only=True)
class GluedFeatureAligner(FeatureMatchVote):
    """``aligner(map_img, query_img) -> Alignment`` from ``backend.features`` and ``glue.match``; detections are
    ignored.

    max_dy_px: matches whose vertical difference exceeds it are dropped (None: no limit); bin_px/window_px: the
    histogram vote; min_votes: fewer votes in the winning window -> undecided. Pixel parameters are given at
    ``reference_width`` and scale with the images' width. No defaults: conf's. It offers the feature aligners'
    interface (``features``, ``match_pairs``, ``match``, ``vote``, ``teach``, ``repeat``), so the landmark aligners
    that mask or steer local features take it as their ``fine`` aligner.
    """

    uses_detections = False

    backend: Any
    glue: Any
    max_dy_px: float | None
    bin_px: float
    window_px: float
    min_votes: int
    reference_width: int

    def features(self, img: np.ndarray, mask: np.ndarray | None = None) -> SizedFeatures:
        """The backend's keypoints of ``img`` (only inside ``mask`` where given), with the image's size."""
        f = self.backend.features(img, mask)
        return SizedFeatures(f.xy, f.desc, (img.shape[1], img.shape[0]))

    def match_pairs(self, map_f: SizedFeatures, query_f: SizedFeatures, width: int) -> tuple[np.ndarray, np.ndarray]:
        """``(query_idx, map_idx)`` of the matcher's matches within the vertical limit, for images ``width`` wide."""
        qi, mi = self.glue.match(map_f, query_f)
        if self.max_dy_px is not None and len(qi):
            ok = np.abs(query_f.xy[qi, 1] - map_f.xy[mi, 1]) <= self.max_dy_px * scale(width, self.reference_width)
            qi, mi = qi[ok], mi[ok]
        return qi, mi
