"""Descriptor matching rules shared by every matching aligner (SIFT, masked SIFT, fused, mean colour, histogram).

Matching works on a distance matrix between query items (rows) and map items (columns); a pair that a constraint
forbids (vertical limit, search window) has distance ``inf`` and is never matched. Each query item is matched to
its nearest map item and the match is kept according to the rule:

- ``"nn"``: always (plain nearest neighbour).
- ``"mutual"``: the query item is also the map item's nearest query item (cross-check, mutual nearest neighbour).
- ``"ratio"``: Lowe's ratio test, nearest distance < ``ratio`` x second-nearest distance (a missing second
  candidate, distance inf, passes: the match is unambiguous among the allowed candidates).
"""

from __future__ import annotations

import numpy as np

MATCHERS = ("nn", "mutual", "ratio")


def check_matcher(matcher: str) -> None:
    """Raise ValueError for an unknown matching rule (aligners call it in their constructors)."""
    if matcher not in MATCHERS:
        raise ValueError(f"matcher must be one of {MATCHERS}, got {matcher!r}")


def select_matches(dist: np.ndarray, matcher: str = "mutual", ratio: float = 0.8) -> tuple[np.ndarray, np.ndarray]:
    """Matches from a (Q, M) distance matrix (non-negative; inf = forbidden) by the rule ``matcher``.

    ``dist`` is used as scratch space by the ratio test and restored before returning.

    Returns ``(query_idx, map_idx)``, two equal-length int arrays; empty when nothing matches.
    """
    check_matcher(matcher)
    dist = np.asarray(dist)
    if dist.ndim != 2 or dist.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    rows = np.arange(dist.shape[0])
    best = np.argmin(dist, axis=1)
    nearest = dist[rows, best]
    keep = np.isfinite(nearest)
    if matcher == "mutual":
        # The column minimum instead of a column argmin: numpy reduces along axis 0 far faster with min, and
        # an exact tie of two query descriptors (both then kept) is vanishingly rare for real descriptors.
        keep &= nearest <= dist.min(axis=0)[best]
    elif matcher == "ratio" and dist.shape[1] >= 2:
        # Second-nearest distance: hide each row's nearest for one row-wise min (cheaper than a partition).
        dist[rows, best] = np.inf
        second = dist.min(axis=1)
        dist[rows, best] = nearest
        keep &= nearest < ratio * second
    return rows[keep], best[keep]


def euclidean_distances(query_desc: np.ndarray, map_desc: np.ndarray) -> np.ndarray:
    """(Q, M) float32 Euclidean distances between descriptor rows.

    float32 is ample here: the rounding of the expansion |q|^2 + |m|^2 - 2 q.m is about 1e-7 of the squared
    descriptor norms, far below the gaps between candidate distances, and it halves time and memory for the
    thousands of SIFT keypoints of contrast threshold 0.
    """
    q = np.asarray(query_desc, np.float32).reshape(len(query_desc), -1)
    m = np.asarray(map_desc, np.float32).reshape(len(map_desc), -1)
    sq = q @ m.T
    sq *= -2.0
    sq += (q * q).sum(1)[:, None]
    sq += (m * m).sum(1)[None, :]
    np.maximum(sq, 0.0, out=sq)
    return np.sqrt(sq, out=sq)


def match_positions(
    map_xy: np.ndarray,
    query_xy: np.ndarray,
    dist: np.ndarray,
    matcher: str = "mutual",
    ratio: float = 0.8,
    max_dy: float | None = None,
    dy_before_matching: bool = True,
) -> np.ndarray:
    """Horizontal differences ``x(query) - x(map)`` of the matches of positioned items.

    map_xy (M, 2), query_xy (Q, 2): item positions (x, y) in pixels; dist: their (Q, M) descriptor distances
        (it is modified in place where a constraint forbids a pair).
    max_dy: vertical limit in pixels (None: none). With ``dy_before_matching`` it restricts the candidates
        (a query item only competes among map items within the limit); otherwise matches are made without it
        and those exceeding it are dropped afterwards.
    """
    map_xy = np.asarray(map_xy, np.float32).reshape(-1, 2)
    query_xy = np.asarray(query_xy, np.float32).reshape(-1, 2)
    if len(map_xy) == 0 or len(query_xy) == 0:
        return np.zeros(0)
    if max_dy is not None and dy_before_matching:
        dist[np.abs(query_xy[:, None, 1] - map_xy[None, :, 1]) > max_dy] = np.inf
    qi, mi = select_matches(dist, matcher, ratio)
    if max_dy is not None and not dy_before_matching:
        ok = np.abs(query_xy[qi, 1] - map_xy[mi, 1]) <= max_dy
        qi, mi = qi[ok], mi[ok]
    return query_xy[qi, 0].astype(np.float64) - map_xy[mi, 0]
