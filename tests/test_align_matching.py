"""The banded, blocked matcher against the dense distance matrix, its memory bound, the keypoint budget, and the
teach/repeat split of the aligners (the map side computed once gives the same answer as a whole call)."""

import tracemalloc
from dataclasses import replace

import numpy as np
import pytest
from threadpoolctl import threadpool_info

from landmarks.align import matching
from landmarks.align.base import repeat, teach
from landmarks.align.matching import MATCHERS, euclidean_distances, match_in_band, match_positions, select_matches
from landmarks.align.sift import match_features, sift_features
from tests.test_align_aligners import ALL_ALIGNERS, make_pair


def random_items(rng, n, height=120.0, width=320.0, dim=16):
    xy = np.column_stack([rng.uniform(0, width, n), rng.uniform(0, height, n)]).astype(np.float32)
    return xy, rng.random((n, dim)).astype(np.float32)


def dense_matches(m_xy, m_d, q_xy, q_d, matcher, ratio, max_dy):
    dist = euclidean_distances(q_d, m_d)
    if max_dy is not None:
        dist[np.abs(q_xy[:, None, 1] - m_xy[None, :, 1]) > max_dy] = np.inf
    return select_matches(dist, matcher, ratio)


@pytest.mark.parametrize("matcher", MATCHERS)
@pytest.mark.parametrize("max_dy", [None, 30.0, 5.0])
@pytest.mark.parametrize("block_rows", [1, 7, 128])
def test_band_equals_dense(matcher, max_dy, block_rows):
    rng = np.random.default_rng(3)
    m_xy, m_d = random_items(rng, 300)
    q_xy, q_d = random_items(rng, 250)
    expected = dense_matches(m_xy, m_d, q_xy, q_d, matcher, 0.9, max_dy)
    got = match_in_band(m_xy, m_d, q_xy, q_d, matcher, 0.9, max_dy, block_rows=block_rows, max_block=5000)
    assert len(expected[0]) > 10
    np.testing.assert_array_equal(got[0], expected[0])
    np.testing.assert_array_equal(got[1], expected[1])


def test_band_planted_match_wins_only_inside_the_band():
    # Query item 0 is a copy of map item 0 (48 rows higher) and nearly a copy of map item 1 (in the band).
    m_xy = np.array([[100, 10], [150, 60]], np.float32)
    m_d = np.array([[1, 0, 0], [0.9, 0.1, 0]], np.float32)
    q_xy = np.array([[110, 58]], np.float32)
    q_d = np.array([[1, 0, 0]], np.float32)
    assert [list(v) for v in match_in_band(m_xy, m_d, q_xy, q_d, "nn", max_dy=30)] == [[0], [1]]
    assert [list(v) for v in match_in_band(m_xy, m_d, q_xy, q_d, "nn", max_dy=None)] == [[0], [0]]
    assert [len(v) for v in match_in_band(m_xy, m_d, q_xy, q_d, "nn", max_dy=1)] == [0, 0]
    assert [len(v) for v in match_in_band(m_xy[:0], m_d[:0], q_xy, q_d, "mutual", max_dy=30)] == [0, 0]


def test_band_memory_is_bounded():
    # 20000 x 20000 items: the dense float32 matrix alone would take 1.6 GB; the blocks stay near max_block.
    rng = np.random.default_rng(0)
    m_xy, m_d = random_items(rng, 20000, height=3200, dim=8)
    q_xy, q_d = random_items(rng, 20000, height=3200, dim=8)
    tracemalloc.start()
    qi, _ = match_in_band(m_xy, m_d, q_xy, q_d, "mutual", max_dy=30.0, max_block=1 << 18)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert len(qi) > 0
    assert peak < 60e6, f"peak {peak / 1e6:.0f} MB"


def test_match_features_equals_the_dense_rule_on_real_keypoints():
    map_img, query_img, _, _ = make_pair()
    params = ALL_ALIGNERS["sift"]().params  # the baseline's extraction (RootSIFT, 5 octave layers)
    m, q = sift_features(map_img, None, params), sift_features(query_img, None, params)
    for matcher in MATCHERS:
        for vertical in ("guided", "filter"):
            dx = match_features(m, q, matcher, 0.8, 30.0, vertical)
            dist = euclidean_distances(q.desc, m.desc)
            expected = match_positions(m.xy, q.xy, dist, matcher, 0.8, 30.0, vertical == "guided")
            np.testing.assert_array_equal(np.sort(dx), np.sort(expected))


def test_keypoint_budget_keeps_the_strongest_per_area():
    map_img, _, _, _ = make_pair()
    plain = ALL_ALIGNERS["sift_study"]().params  # the study's extraction: OpenCV's SIFT, contrast threshold 0
    all_f = sift_features(map_img, None, plain)
    budget = replace(plain, keypoints_per_kpx=2.0)  # 2 per 1000 px of 320 x 160: at most 103
    few = sift_features(map_img, None, budget)
    assert len(all_f) > 103 >= len(few) > 90
    # A twice-as-large image gets four times the budget.
    big = np.kron(map_img, np.ones((2, 2, 1), np.uint8))
    assert len(sift_features(big, None, budget)) > 3 * 103
    with pytest.raises(ValueError):
        sift_features(map_img, None, replace(plain, keypoints_per_kpx=-1))


@pytest.mark.parametrize("make", ["sift", "sift_study", "sift_masked", "fused_position", "position"])
def test_teach_then_repeat_equals_a_whole_call(make):
    aligner = ALL_ALIGNERS[make]()
    for k in (12, -20):
        map_img, query_img, map_det, query_det = make_pair(k)
        whole = aligner(map_img, query_img, map_det, query_det)
        taught = teach(aligner, map_img, map_det)
        assert repeat(aligner, taught, query_img, query_det) == whole
        assert whole.ok and abs(whole.shift_px - k) < 3


def test_band_products_run_on_one_blas_thread_and_the_threads_come_back(monkeypatch):
    def blas_threads():
        return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]

    seen = []

    class Recording(np.ndarray):  # records the BLAS threads at each block's product
        def __matmul__(self, other):
            seen.append(blas_threads())
            return np.asarray(self) @ np.asarray(other)

    original = matching.scores_rows
    monkeypatch.setattr(matching, "scores_rows", lambda *a, **k: original(*a, **k).view(Recording))
    before = blas_threads()
    rng = np.random.default_rng(1)
    m_xy, m_d = random_items(rng, 300)
    q_xy, q_d = random_items(rng, 300)
    matching.match_in_band(m_xy, m_d, q_xy, q_d, "mutual", max_dy=30.0)
    assert len(seen) >= 3 and all(n == 1 for threads in seen for n in threads)
    assert blas_threads() == before
