"""Mask convolution (S): the union of each image's detection masks, cross-correlated horizontally.

The binary union masks of the map and the query image are correlated over horizontal shifts only (the robot
corrects its heading; vertical motion is small); the shift with the largest overlap wins. The idea of the study:
the detector keeps only landmarks, so the changing parts of the scene that throw plain image correlation off are
absent from the masks.
"""

from __future__ import annotations

import numpy as np
from scipy.fft import irfft, next_fast_len, rfft

from landmarks.align.base import Alignment
from landmarks.align.regions import has_detections, scale, union_mask
from landmarks.detect.detections import Detections


def row_correlation(map_arr: np.ndarray, query_arr: np.ndarray, max_shift: int) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal cross-correlation of two H x W arrays: ``c[s] = sum_{y,x} map[y, x] * query[y, x + s]``.

    Values outside the arrays count as zero (no wrap-around). A map column u meets query column u + s, so the
    peak lies at the shift x(query) - x(map). Returns ``(shifts, c)`` for shifts -max_shift..max_shift, with
    max_shift clipped to W - 1.
    """
    width = map_arr.shape[1]
    max_shift = int(min(max(max_shift, 0), width - 1))
    # Zero-padding to n >= W + max_shift keeps the circular correlation's aliased lags (beyond +-(W - 1)) out of
    # the window of shifts returned.
    n = next_fast_len(width + max_shift, real=True)
    spectrum = (np.conj(rfft(map_arr, n, axis=1)) * rfft(query_arr, n, axis=1)).sum(axis=0)
    corr = irfft(spectrum, n)
    shifts = np.arange(-max_shift, max_shift + 1)
    return shifts, corr[shifts % n]


def best_shift(shifts: np.ndarray, scores: np.ndarray) -> int:
    """Index of the highest score; a tie goes to the smallest |shift| (the robot is usually close to its path)."""
    order = np.argsort(np.abs(shifts), kind="stable")
    return int(order[np.argmax(scores[order])])


class ConvAligner:
    """S aligner. max_shift_px: largest |shift| searched, at ``reference_width`` (default: half the width).
    ``votes`` of the result: min(number of map detections, number of query detections)."""

    uses_detections = True

    def __init__(self, max_shift_px: float = 160.0, reference_width: int = 320) -> None:
        self.max_shift_px = max_shift_px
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
        shape = map_img.shape[:2]
        max_shift = int(round(self.max_shift_px * scale(shape[1], self.reference_width)))
        shifts, overlap = row_correlation(
            union_mask(map_det, shape).astype(np.float64), union_mask(query_det, shape).astype(np.float64), max_shift
        )
        overlap = np.rint(overlap)  # pixel counts; rounding removes FFT noise so that exact ties are ties
        i = best_shift(shifts, overlap)
        if overlap[i] <= 0:
            return Alignment.undecided()
        return Alignment(float(shifts[i]), min(len(map_det), len(query_det)), True)
