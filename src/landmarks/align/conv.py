"""Mask convolution (S): the union of each image's detection masks, cross-correlated horizontally.

The binary union masks of the map and the query image are correlated over horizontal shifts only (the robot
corrects its heading; vertical motion is small); the shift with the largest overlap wins. The idea of the study:
the detector keeps only landmarks, so the changing parts of the scene that throw plain image correlation off are
absent from the masks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.fft import irfft, next_fast_len, rfft

from landmarks.align.base import Alignment
from landmarks.align.regions import DetectionAligner, Regions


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


@dataclass(frozen=True, kw_only=True)
class ConvAligner(DetectionAligner):
    """S aligner. max_shift_px: largest |shift| searched, at ``reference_width`` (160: half the reference width).
    ``votes`` of the result: min(number of map detections, number of query detections)."""

    max_shift_px: float = 160.0

    def align(
        self, map_img: np.ndarray, query_img: np.ndarray, map_r: Regions, query_r: Regions, s: float
    ) -> Alignment:
        shape = map_img.shape[:2]
        max_shift = int(round(self.max_shift_px * s))
        shifts, overlap = row_correlation(
            map_r.union(shape).astype(np.float64), query_r.union(shape).astype(np.float64), max_shift
        )
        overlap = np.rint(overlap)  # pixel counts; rounding removes FFT noise so that exact ties are ties
        i = best_shift(shifts, overlap)
        if overlap[i] <= 0:
            return Alignment.undecided()
        return Alignment(float(shifts[i]), min(len(map_r), len(query_r)), True)
