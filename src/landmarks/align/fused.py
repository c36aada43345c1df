"""Fused alignment (beyond the study): a landmark aligner's coarse shift, refined by SIFT within a window.

Landmark aligners are robust but imprecise; SIFT voting is precise but fails when wrong matches outvote the true
ones. Here the landmark aligner proposes a coarse shift c; the SIFT matches (made over the whole images, exactly as
the baseline makes them) vote only where their dx lies in [c - w, c + w], so wrong matches elsewhere cannot win.

Matching is deliberately not restricted to the window: every query keypoint would then find some partner in it,
and when the true shift lies outside the window those forced matches pile up at the window's edge nearest to it,
looking like strong support. Unrestricted matches leave only chance votes in a wrong window.

- The landmark aligner is undecided: plain SIFT over the whole image (the baseline's answer).
- Fewer than ``min_votes`` votes in the window: keep the coarse shift (SIFT has nothing reliable to add).
"""

from __future__ import annotations

from dataclasses import KW_ONLY, dataclass

import numpy as np

from landmarks.align.base import Aligner, Alignment, TeachRepeat, repeat, teach
from landmarks.align.regions import scale
from landmarks.align.sift import SiftAligner, SiftFeatures
from landmarks.types.detections import Detections


@dataclass(frozen=True)
class FusedAligner(TeachRepeat):
    """Fused aligner. Detections are passed through to ``coarse`` (hence ``uses_detections``, as a landmark
    aligner; SIFT itself ignores them).

    coarse: the landmark aligner giving the coarse shift (any aligner object).
    fine: the SIFT aligner whose extraction, matching rule, vertical limit and voting refine it (conf: the
        baseline's, conf/aligner/sift.yaml).
    window_px: half-width w of the search window around the coarse shift, at ``reference_width``.
    min_votes: fewest votes in the window for the refinement to replace the coarse shift.
    ``votes`` of the result: the refinement's votes, or the coarse aligner's where it is kept.
    """

    uses_detections = True

    coarse: Aligner
    _: KW_ONLY
    fine: SiftAligner
    window_px: float = 20.0
    min_votes: int = 3
    reference_width: int

    def teach(self, map_img: np.ndarray, map_det: Detections | None) -> tuple[object, SiftFeatures]:
        """The coarse aligner's map side and the map image's SIFT features, computed once at teach time."""
        return teach(self.coarse, map_img, map_det), self.fine.teach(map_img)

    def repeat(self, taught: tuple[object, SiftFeatures], query_img: np.ndarray,
               query_det: Detections | None) -> Alignment:
        coarse_taught, map_f = taught
        coarse = repeat(self.coarse, coarse_taught, query_img, query_det)
        if not coarse.ok:
            return self.fine.repeat(map_f, query_img)
        width = query_img.shape[1]
        w = self.window_px * scale(width, self.reference_width)
        dx = self.fine.match(map_f, self.fine.features(query_img), width)
        refined = self.fine.vote(dx[np.abs(dx - coarse.shift_px) <= w], width)
        if not refined.ok or refined.votes < self.min_votes:
            return coarse
        return refined
