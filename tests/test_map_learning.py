"""A taught map learns from its repeats (issue 35, part 4): it keeps the features its later runs re-found under
enough conditions, and drops those of a thing that was there only when the path was taught."""

from __future__ import annotations

import numpy as np
import pytest
from test_align_xfeat import textured
from test_route_map import sift_spec, taught, view

from landmarks.align.base import repeat
from landmarks.navigation.map_learning import LearningRule, learn_from_repeats

RULE = LearningRule(inlier_px=3.0, min_votes=8, min_refound=0.5, min_conditions=2, min_kept=5)
MOVER = (slice(40, 120), slice(200, 300))  # rows, columns of the map image where a parked car stood at teach time


def with_mover(route):
    """The map of place p1 taught with a textured object (seen only then) over part of its view."""
    image = view(1).copy()
    image[MOVER] = textured(99, h=80, w=100)
    route.images["p1"] = image
    route.taught["p1"] = route.aligner.teach(image)
    return route


def runs(n: int, shift: int = 5):
    """``n`` repeat runs: every place seen again, moved by ``shift`` px, without the mover."""
    return [{f"p{i}": view(i, shift + k) for i in range(4)} for k in range(n)]


def on_mover(xy: np.ndarray) -> np.ndarray:
    rows, cols = MOVER
    return (xy[:, 1] >= rows.start) & (xy[:, 1] < rows.stop) & (xy[:, 0] >= cols.start) & (xy[:, 0] < cols.stop)


def test_a_thing_seen_only_at_teach_time_is_dropped_and_the_structure_kept():
    route = with_mover(taught(sift_spec()))
    before = route.taught["p1"]
    assert on_mover(before.xy).sum() >= 20  # the mover has features of its own
    learned = learn_from_repeats(route, runs(4), ["day", "night", "day", "night"], "day", RULE)
    after = learned.route.taught["p1"]
    assert on_mover(after.xy).sum() <= 0.1 * on_mover(before.xy).sum()
    assert (~on_mover(after.xy)).sum() >= 0.5 * (~on_mover(before.xy)).sum()
    assert learned.kept["p1"] == len(after.xy) < learned.taught["p1"] == len(before.xy)
    assert route.taught["p1"] is before  # the route itself is left as taught
    a = repeat(learned.route.aligner, after, view(1, 7), None)
    assert a.ok and abs(a.shift_px - 7) <= 1
    assert learned.route.info["provenance"]["learned_from"]["runs"] == 4


def test_runs_of_one_condition_prune_under_the_capped_rule():
    """Runs all by day, a day map: ``min_conditions`` 2 is capped at the one condition seen, so the structure the
    runs re-find is kept; unlabelled runs count as one condition, the same."""
    route = with_mover(taught(sift_spec()))
    day = learn_from_repeats(route, runs(3), ["day"] * 3, "day", RULE)
    assert 0 < day.kept["p1"] < day.taught["p1"]
    unlabelled = learn_from_repeats(route, runs(3), [None] * 3, None, RULE)
    assert unlabelled.kept == day.kept


def test_a_place_with_too_little_evidence_stays_as_taught():
    route = taught(sift_spec())
    blank = [{f"p{i}": np.full_like(view(i), 128) for i in range(4)} for _ in range(3)]
    learned = learn_from_repeats(route, blank, ["day", "night", "day"], "day", RULE)
    assert learned.kept == learned.taught and learned.kept_fraction == 1.0


def test_the_learning_is_deterministic_and_needs_local_features():
    route = with_mover(taught(sift_spec()))
    a = learn_from_repeats(route, runs(2), ["day", "night"], "day", RULE)
    b = learn_from_repeats(route, runs(2), ["day", "night"], "day", RULE)
    assert all(np.array_equal(a.route.taught[k].xy, b.route.taught[k].xy) for k in a.kept)
    with pytest.raises(ValueError, match="2 runs but 1 condition"):
        learn_from_repeats(route, runs(2), ["day"], "day", RULE)
    route.taught["p0"] = object()
    with pytest.raises(TypeError, match="only a local-feature aligner's map"):
        learn_from_repeats(route, runs(1), ["day"], "day", RULE)
