"""Histogram voting: the consensus step shared by the feature aligners (SIFT, masked SIFT, fused).

Each match votes with its horizontal difference ``dx = x(query) - x(map)``. Individual matches are unreliable
(repetitive foliage, appearance change), but the true shift collects many votes at one value while wrong matches
spread out, so the densest window of the dx histogram is a robust estimate of the shift. The mean of the votes
inside that window then gives a sub-bin estimate.
"""

from __future__ import annotations

import numpy as np


def histogram_vote(dx: np.ndarray, bin_width: float = 1.0, window: float = 5.0,
                   weights: np.ndarray | None = None) -> tuple[float, int]:
    """The shift supported by the most horizontal differences, and the number of votes supporting it.

    dx: (N,) horizontal differences of matches, in pixels.
    bin_width: histogram bin width in pixels (> 0).
    window: width of the sliding window in pixels; it is rounded to a whole number of bins (at least one).
    weights: (N,) non-negative weight of each vote (None: one each). The window of the largest total weight
        wins and the shift is the weighted mean inside it; ``votes`` still counts the matches inside.

    Bins are ``[k * bin_width, (k + 1) * bin_width)`` for integer k. The window of ``round(window / bin_width)``
    consecutive bins holding the most votes wins (ties: the leftmost window, so the result is deterministic);
    the shift is the mean of the dx values falling in it and ``votes`` is their count.
    Returns ``(0.0, 0)`` for no votes.
    """
    if bin_width <= 0:
        raise ValueError(f"bin_width must be positive, got {bin_width}")
    dx = np.asarray(dx, dtype=np.float64).reshape(-1)
    w = None if weights is None else np.asarray(weights, dtype=np.float64).reshape(-1)
    if w is not None and (w.shape != dx.shape or (w < 0).any()):
        raise ValueError(f"weights must be {len(dx)} non-negative numbers, got shape {w.shape}")
    finite = np.isfinite(dx) if w is None else np.isfinite(dx) & (w > 0)
    dx = dx[finite]
    w = None if w is None else w[finite]
    if len(dx) == 0:
        return 0.0, 0
    n_window = max(1, int(round(window / bin_width)))
    bins = np.floor(dx / bin_width).astype(np.int64)
    first = bins.min()
    counts = np.bincount(bins - first, weights=w)
    # Sum over every run of n_window consecutive bins ("full" so that windows hanging over either end, which
    # hold fewer bins, are still candidates: a window never beats the full one that contains it).
    sums = np.convolve(counts, np.ones(n_window, counts.dtype), mode="full")
    best = int(np.argmax(sums))  # the window covers bins [best - n_window + 1, best] relative to `first`
    # Select by bin index, not by comparing dx with float edges, so membership agrees exactly with the counts.
    rel = bins - first
    inside = (rel >= best - n_window + 1) & (rel <= best)
    shift = dx[inside].mean() if w is None else np.average(dx[inside], weights=w[inside])
    return float(shift), int(inside.sum())
