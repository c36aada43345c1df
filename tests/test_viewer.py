"""The failure viewer (landmarks.evaluate.viewer): which pairs it shows and what it draws where."""

from __future__ import annotations

import math

import numpy as np
import pytest

from landmarks.data.records import DataError, Dataset, ImageRecord, Pair
from landmarks.evaluate.viewer import ESTIMATE_COLOUR, TRUE_COLOUR, pair_caption, pair_panel, pick_pairs, stack_panels


def test_pick_pairs_largest_first_and_typical_from_the_middle():
    errors = np.array([1.0, 50.0, 3.0, 2.0, 80.0, 4.0, 5.0, 6.0, 7.0, 100.0, 8.0, 9.0])
    largest, typical = pick_pairs(errors, n_largest=3, n_typical=4, seed=0)
    assert largest.tolist() == [9, 4, 1]
    rest = np.delete(errors, largest)
    lo, hi = np.quantile(rest, [0.25, 0.75])
    assert len(typical) == 4 and set(typical).isdisjoint(largest)
    assert all(lo <= errors[i] <= hi for i in typical) and list(errors[typical]) == sorted(errors[typical])
    assert pick_pairs(errors, 3, 4, seed=0)[1].tolist() == typical.tolist()  # deterministic


def test_pick_pairs_without_ground_truth_samples_all():
    largest, typical = pick_pairs(np.full(10, np.nan), n_largest=3, n_typical=4)
    assert largest.size == 0 and len(set(typical)) == 4
    assert [a.size for a in pick_pairs([], 3, 4)] == [0, 0]


def test_pair_panel_draws_true_and_estimated_shift_on_the_query():
    h, w = 40, 100
    grey = np.full((h, w, 3), 100, np.uint8)
    masks = np.zeros((1, h, w), bool)
    masks[0, 10:20, 10:30] = True
    panel = pair_panel(grey, grey, gt_px=20.0, estimate_px=-30.0, map_masks=masks, caption="pair 1")
    top = panel.shape[0] - h - 16
    query = panel[top:top + h, w + 4:]
    assert (query[h // 2, w // 2 + 20] == TRUE_COLOUR).all()
    assert (query[h // 2, w // 2 - 30] == ESTIMATE_COLOUR).all()
    mapped = panel[top:top + h, :w]
    assert (mapped[15, 10] != 100).any() and (mapped[15, 20] == 100).all()  # outlined, not filled
    no_gt = pair_panel(grey, grey, gt_px=math.nan, estimate_px=-30.0)
    assert not (no_gt == TRUE_COLOUR).all(axis=2).any()
    assert stack_panels([panel, panel]).shape == (2 * panel.shape[0] + 6, panel.shape[1], 3)


def test_caption():
    assert pair_caption(3, "a", "b", 5.0, -1.0) == "pair 3  a | b  true +5.0  est -1.0  error 6.0 px"
    assert "no ground truth" in pair_caption(3, "a", "b", math.nan, -1.0)


def test_dataset_pairs_all_or_none_with_ground_truth():
    recs = (ImageRecord("a", 0, 0, 0.0), ImageRecord("b", 0, 1, 1.0), ImageRecord("c", 0, 2, 2.0))
    mk = lambda gts: Dataset("d", recs, tuple(Pair(i, "a", q, g) for i, (q, g) in enumerate(zip("bc", gts))),
                             1, 1, lambda i: None)
    assert mk([1.0, 2.0]).has_ground_truth and not mk([math.nan, math.nan]).has_ground_truth
    for bad in ([1.0, math.nan], [math.inf, 2.0]):
        with pytest.raises(DataError, match="non-finite ground-truth shift"):
            mk(bad)
