"""Masked colour convolution (SC): grayscale images restricted to the union masks, correlated horizontally.

As the mask convolution (S), but scoring each horizontal shift by the zero-normalised cross-correlation (ZNCC) of
the grayscale values over the pixels where both shifted masks overlap (masked normalised cross-correlation,
Padfield 2012, computed with FFTs). Normalising makes the score insensitive to brightness and contrast changes
between visits and to how much of the masks overlap; shifts whose overlap is smaller than ``min_overlap`` of the
smaller mask are not considered, since a correlation over a few pixels is meaningless.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from landmarks.align.base import Alignment
from landmarks.align.conv import best_shift, row_correlation
from landmarks.align.regions import DetectionAligner, Regions, gray


def masked_zncc(
    map_gray: np.ndarray, map_mask: np.ndarray, query_gray: np.ndarray, query_mask: np.ndarray, max_shift: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ZNCC of the masked grayscale images for each horizontal shift s (query column u + s against map column u).

    Returns ``(shifts, zncc, overlap)``: overlap is the number of pixels where both masks meet; zncc is NaN where
    the overlap or either image's variance over it is zero.
    """
    ma, mb = map_mask.astype(np.float64), query_mask.astype(np.float64)
    # ZNCC ignores a constant offset, so centring on the masked means first only improves the numerics.
    a = (map_gray.astype(np.float64) - map_gray[map_mask].mean()) / 255.0 * ma
    b = (query_gray.astype(np.float64) - query_gray[query_mask].mean()) / 255.0 * mb
    shifts, n = row_correlation(ma, mb, max_shift)
    sum_a = row_correlation(a, mb, max_shift)[1]
    sum_b = row_correlation(ma, b, max_shift)[1]
    sum_aa = row_correlation(a * a, mb, max_shift)[1]
    sum_bb = row_correlation(ma, b * b, max_shift)[1]
    sum_ab = row_correlation(a, b, max_shift)[1]
    n = np.rint(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        cov = sum_ab - sum_a * sum_b / n
        var = (sum_aa - sum_a**2 / n) * (sum_bb - sum_b**2 / n)
        zncc = np.where((n > 0) & (var > 1e-12), cov / np.sqrt(var), np.nan)
    return shifts, zncc, n


@dataclass(frozen=True, kw_only=True)
class ConvColourAligner(DetectionAligner):
    """SC aligner. max_shift_px: largest |shift| searched at ``reference_width`` (160: half the reference width);
    min_overlap: a shift counts only where the masks overlap in at least this fraction of the smaller union mask.
    ``votes`` of the result: min(number of map detections, number of query detections)."""

    max_shift_px: float = 160.0
    min_overlap: float = 0.25

    def align(
        self, map_img: np.ndarray, query_img: np.ndarray, map_r: Regions, query_r: Regions, s: float
    ) -> Alignment:
        shape = map_img.shape[:2]
        map_mask, query_mask = map_r.union(shape), query_r.union(shape)
        max_shift = int(round(self.max_shift_px * s))
        shifts, zncc, overlap = masked_zncc(gray(map_img), map_mask, gray(query_img), query_mask, max_shift)
        enough = overlap >= max(1.0, self.min_overlap * min(map_mask.sum(), query_mask.sum()))
        score = np.where(enough & np.isfinite(zncc), zncc, -np.inf)
        i = best_shift(shifts, score)
        if not np.isfinite(score[i]):
            return Alignment.undecided()
        return Alignment(float(shifts[i]), min(len(map_r), len(query_r)), True)
