"""Histogram voting and the descriptor matching rules, on hand-computed cases."""

import numpy as np
import pytest

from landmarks.align.matching import match_positions, select_matches
from landmarks.align.voting import histogram_vote


def test_no_votes():
    assert histogram_vote(np.zeros(0)) == (0.0, 0)
    assert histogram_vote([np.nan, np.inf]) == (0.0, 0)


def test_single_vote():
    assert histogram_vote([7.25]) == (7.25, 1)


def test_mode_window_and_mean_refinement():
    # bins of 1 px, window of 5 bins: [10, 15) holds 10, 10, 11, 12 (4 votes); -30 and 50 are outliers.
    shift, votes = histogram_vote([10, 10, 11, 12, -30, 50], bin_width=1, window=5)
    assert votes == 4
    assert shift == pytest.approx((10 + 10 + 11 + 12) / 4)


def test_window_width_decides_which_cluster_wins():
    dx = [0, 0, 0, 20, 21, 22, 23]
    # One-pixel window: the triple at 0 beats any single bin of the spread cluster.
    assert histogram_vote(dx, 1, 1) == (0.0, 3)
    # Four-pixel window: [20, 24) gathers four votes.
    assert histogram_vote(dx, 1, 4) == (pytest.approx(21.5), 4)


def test_coarse_bins():
    # Bins of 4 px: [8, 12) holds 8.5, 9, 11.9; one-bin window.
    assert histogram_vote([8.5, 9, 11.9, 12.1, -3], 4, 4) == (pytest.approx((8.5 + 9 + 11.9) / 3), 3)


def test_tie_goes_to_leftmost_window():
    assert histogram_vote([-5, -5, 30, 30], 1, 1) == (-5.0, 2)


def test_negative_and_fractional_bins_are_exact():
    # floor(-2.5) = -3 and floor(-2.4) = -3: the same bin, so both vote together.
    assert histogram_vote([-2.5, -2.4, 7], 1, 1) == (pytest.approx(-2.45), 2)
    # 0.3 / 0.1 is 2.999...: membership follows the bin index, never float edges.
    assert histogram_vote([0.3, 0.3, 0.1], 0.1, 0.1)[1] == 2


def test_bad_bin_width():
    with pytest.raises(ValueError):
        histogram_vote([1.0], bin_width=0)


DIST = np.array(
    [
        [1.0, 5.0, 9.0],  # query 0: nearest map 0, ratio 1/5
        [1.5, 1.6, 9.0],  # query 1: nearest map 0 too (ambiguous: ratio 0.94), loses the cross-check to query 0
        [9.0, 9.0, 2.0],  # query 2: nearest map 2, ratio 2/9
    ]
)


def test_select_matches_rules():
    assert [list(v) for v in select_matches(DIST.copy(), "nn")] == [[0, 1, 2], [0, 0, 2]]
    assert [list(v) for v in select_matches(DIST.copy(), "mutual")] == [[0, 2], [0, 2]]
    assert [list(v) for v in select_matches(DIST.copy(), "ratio", 0.8)] == [[0, 2], [0, 2]]
    assert [list(v) for v in select_matches(DIST.copy(), "ratio", 0.95)] == [[0, 1, 2], [0, 0, 2]]


def test_select_matches_forbidden_and_empty():
    d = np.full((2, 2), np.inf)
    d[1, 1] = 3.0
    assert [list(v) for v in select_matches(d, "nn")] == [[1], [1]]
    assert [len(v) for v in select_matches(np.zeros((0, 4)), "mutual")] == [0, 0]
    with pytest.raises(ValueError):
        select_matches(d, "best")


def test_match_positions_vertical_limit_before_and_after():
    map_xy = np.array([[100.0, 10.0], [150.0, 60.0]])
    query_xy = np.array([[110.0, 58.0]])
    # Descriptor-wise the query looks like map 0, which lies 48 px higher.
    dist = np.array([[1.0, 2.0]])
    # Guided: map 0 is no candidate, so the query matches map 1 (dx = -40).
    assert list(match_positions(map_xy, query_xy, dist.copy(), "nn", max_dy=30)) == [-40.0]
    # Filter: the query matches map 0 and the match is then dropped.
    assert len(match_positions(map_xy, query_xy, dist.copy(), "nn", max_dy=30, dy_before_matching=False)) == 0
