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

import functools

import numpy as np
from threadpoolctl import ThreadpoolController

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
    sq = squared_distances(q, m, (q * q).sum(1), (m * m).sum(1))
    return np.sqrt(sq, out=sq)


def squared_distances(q: np.ndarray, m: np.ndarray, q_sq: np.ndarray, m_sq: np.ndarray) -> np.ndarray:
    """(Q, M) float32 squared Euclidean distances |q|^2 + |m|^2 - 2 q.m of float32 rows, given their squared norms
    (clipped at 0: rounding can make the expansion slightly negative)."""
    sq = q @ m.T
    sq *= -2.0
    sq += q_sq[:, None]
    sq += m_sq[None, :]
    np.maximum(sq, 0.0, out=sq)
    return sq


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


@functools.cache
def blas_libraries() -> ThreadpoolController:
    """The process's BLAS libraries, found once: finding them is slow next to limiting them, which runs per match."""
    return ThreadpoolController()


def scores_rows(desc: np.ndarray, order: np.ndarray, query: bool) -> np.ndarray:
    """Descriptor rows taken in ``order`` and extended by two columns, so that one product of a query row and a map
    row is ``q.m - |q|^2/2 - |m|^2/2 = -|q - m|^2 / 2``: query rows ``[q, -|q|^2/2, -1/2]``, map rows
    ``[m, 1, |m|^2]``. The whole distance then comes out of the matrix product, with no pass over the block to add
    the norms; the nearest item is the one of the largest score."""
    n, dim = desc.shape
    rows = np.empty((n, dim + 2), np.float32)
    rows[:, :dim] = desc[order]
    sq = np.einsum("ij,ij->i", rows[:, :dim], rows[:, :dim])
    if query:
        rows[:, dim], rows[:, dim + 1] = -0.5 * sq, -0.5
    else:
        rows[:, dim], rows[:, dim + 1] = 1.0, sq
    return rows


def match_in_band(
    map_xy: np.ndarray,
    map_desc: np.ndarray,
    query_xy: np.ndarray,
    query_desc: np.ndarray,
    matcher: str = "mutual",
    ratio: float = 0.8,
    max_dy: float | None = None,
    block_rows: int = 64,
    max_block: int = 1 << 21,
) -> tuple[np.ndarray, np.ndarray]:
    """Matches of positioned descriptors, a query item competing only among map items within ``max_dy`` rows.

    The same rule and result as ``select_matches`` on the full Euclidean distance matrix with pairs beyond the
    vertical limit forbidden (``match_positions(..., dy_before_matching=True)``), computed without that matrix:
    map and query items are sorted by their row, query items are taken in blocks of at most ``block_rows``, and
    each block is compared only with the map items whose rows its band can reach. No block holds more than
    ``max_block`` scores (about ``4 * max_block`` bytes; a single query row may exceed it only if one row
    meets more map items), so memory stays bounded whatever the number of keypoints, and the work falls with the
    band's share of the image height (a map item is within the limit when its row lies in ``[y - max_dy,
    y + max_dy]``, both ends computed in float32). Each block is one matrix product of ``scores_rows`` (minus half
    the squared distances, so no square root is taken and the ratio test compares ``ratio**2``); as rows and
    columns are sorted, only the block's two fringes, the columns outside some of its rows' bands, are masked.

    map_xy (M, 2), query_xy (Q, 2): positions (x, y); map_desc (M, D), query_desc (Q, D): descriptors.
    max_dy: the vertical limit in pixels; None compares every pair.
    Returns ``(query_idx, map_idx)`` into the inputs as given, sorted by query index.
    """
    check_matcher(matcher)
    q_xy = np.asarray(query_xy, np.float32).reshape(-1, 2)
    m_xy = np.asarray(map_xy, np.float32).reshape(-1, 2)
    n_q, n_m = len(q_xy), len(m_xy)
    empty = np.zeros(0, np.int64), np.zeros(0, np.int64)
    if n_q == 0 or n_m == 0:
        return empty
    q_order = np.argsort(q_xy[:, 1], kind="stable")
    m_order = np.argsort(m_xy[:, 1], kind="stable")
    q_y, m_y = q_xy[q_order, 1], m_xy[m_order, 1]
    q_rows = scores_rows(np.asarray(query_desc, np.float32).reshape(n_q, -1), q_order, query=True)
    m_rows = scores_rows(np.asarray(map_desc, np.float32).reshape(n_m, -1), m_order, query=False)

    best = np.full(n_q, -1, np.int64)  # in sorted map order
    nearest = np.full(n_q, -np.inf, np.float32)  # scores: -(squared distance) / 2
    second = np.full(n_q, -np.inf, np.float32)
    column_best = np.full(n_m, -np.inf, np.float32)  # each map item's best query score (mutual check)
    if max_dy is None:
        row_lo, row_hi = np.zeros(n_q, np.int64), np.full(n_q, n_m, np.int64)
    else:  # the map items each query row may meet; non-decreasing, as the rows are sorted
        row_lo = np.searchsorted(m_y, q_y - np.float32(max_dy), "left")
        row_hi = np.searchsorted(m_y, q_y + np.float32(max_dy), "right")
    columns = np.arange(n_m)
    # One BLAS thread: a block's product is small, and a second BLAS thread only spins on after it, taking the
    # core from the next image's SIFT extraction (OpenCV's threads), which then runs far slower (docs/sift_speed.md).
    # The limit is the process's: matchers overlapping in several threads may restore each other's count early or
    # late, which changes their speed, never their matches.
    with blas_libraries().limit(limits=1, user_api="blas"):
        start = 0
        while start < n_q:
            # The block's rows share one map range; it stops at block_rows rows or max_block scores.
            stop = min(n_q, start + block_rows)
            width = row_hi[start:stop] - row_lo[start]
            fits = np.arange(1, stop - start + 1) * np.maximum(width, 1) <= max_block
            n_fit = stop - start if fits.all() else int(np.argmin(fits))  # argmin: the first row that does not fit
            stop = start + max(1, n_fit)
            lo, hi = int(row_lo[start]), int(row_hi[stop - 1])
            if hi > lo:
                block = q_rows[start:stop] @ m_rows[lo:hi].T
                # Columns before the last row's band starts, or from where the first row's band ends, are outside
                # some rows' bands; every other column is inside all of them.
                left = min(int(row_lo[stop - 1]), hi) - lo
                if left > 0:
                    fringe = block[:, :left]
                    fringe[columns[None, :left] < (row_lo[start:stop] - lo)[:, None]] = -np.inf
                right = max(int(row_hi[start]), lo) - lo
                if right < hi - lo:
                    fringe = block[:, right:]
                    fringe[columns[None, : hi - lo - right] >= (row_hi[start:stop] - lo - right)[:, None]] = -np.inf
                r = np.arange(stop - start)
                arg = np.argmax(block, axis=1)
                near = block[r, arg]
                best[start:stop] = lo + arg
                nearest[start:stop] = near
                if matcher == "ratio" and hi - lo >= 2:
                    block[r, arg] = -np.inf
                    second[start:stop] = block.max(axis=1)
                    block[r, arg] = near
                if matcher == "mutual":
                    np.maximum(column_best[lo:hi], block.max(axis=0), out=column_best[lo:hi])
            start = stop

    keep = np.isfinite(nearest)
    # Back to squared distances (rounding can make the expansion slightly negative: clip at 0, as the dense rule).
    nearest, second, column_best = (np.maximum(-2.0 * v, 0.0) for v in (nearest, second, column_best))
    if matcher == "mutual":
        keep &= nearest <= column_best[np.maximum(best, 0)]
    elif matcher == "ratio":
        keep &= nearest < (ratio * ratio) * second
    q_idx, m_idx = q_order[keep], m_order[best[keep]]
    order = np.argsort(q_idx, kind="stable")
    return q_idx[order].astype(np.int64), m_idx[order].astype(np.int64)
