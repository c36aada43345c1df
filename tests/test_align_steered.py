"""The landmark-steered aligner: its vote rule on a constructed pair, its pieces, and its fallback to SIFT."""

import numpy as np
import pytest
from confs import component

from landmarks.align.sift import SiftFeatures
from landmarks.align.steered import corresponding_instances, instance_of_points, match_weights
from landmarks.align.voting import histogram_vote
from landmarks.types.detections import Detections

H, W = 120, 320


def box_masks(boxes, h=H, w=W):
    masks = np.zeros((len(boxes), h, w), bool)
    for k, (x0, y0, x1, y1) in enumerate(boxes):
        masks[k, y0:y1, x0:x1] = True
    return masks


def features(xy, desc):
    return SiftFeatures(np.asarray(xy, np.float32), np.asarray(desc, np.float32))


def constructed_pair(rng, n_landmark=4, n_background=9, landmark_dx=6.0, background_dx=-40.0):
    """Map and query features whose exact descriptor matches are known: ``n_landmark`` keypoints inside one
    landmark (detected in both images) move by ``landmark_dx``; ``n_background`` keypoints outside every detection
    move together by ``background_dx`` (a repetitive facade that matched its neighbour)."""
    desc = rng.random((n_landmark + n_background, 128))
    desc /= np.linalg.norm(desc, axis=1, keepdims=True)
    map_xy = np.concatenate([np.column_stack([np.linspace(110, 130, n_landmark), np.full(n_landmark, 60.0)]),
                             np.column_stack([np.linspace(200, 280, n_background), np.full(n_background, 90.0)])])
    dx = np.r_[np.full(n_landmark, landmark_dx), np.full(n_background, background_dx)]
    query_xy = map_xy + np.column_stack([dx, np.zeros_like(dx)])
    map_det = Detections.from_masks(box_masks([(100, 40, 140, 80)]))
    query_det = Detections.from_masks(box_masks([(100 + int(landmark_dx), 40, 140 + int(landmark_dx), 80)]))
    return features(map_xy, desc), features(query_xy, desc), map_det, query_det


def test_a_true_landmark_match_outweighs_a_cluster_of_background_matches():
    steered, sift = component("aligner", "steered"), component("aligner", "sift")
    map_f, query_f, map_det, query_det = constructed_pair(np.random.default_rng(0))
    # SIFT alone follows the larger cluster...
    assert sift.vote(sift.match(map_f, query_f, W), W).shift_px == pytest.approx(-40.0)
    # ...the landmarks' 4 matches x landmark_weight outvote 9 background matches x background_weight.
    assert 4 * steered.landmark_weight > 9 * steered.background_weight
    map_inst = instance_of_points(map_f.xy, map_det)
    result = steered.vote_features(map_f, map_inst, query_f, query_det, W)
    assert result.ok and result.shift_px == pytest.approx(6.0) and result.votes == 4
    # Without detections every match weighs the same: the baseline's answer.
    none = steered.vote_features(map_f, instance_of_points(map_f.xy, None), query_f, None, W)
    assert none.shift_px == pytest.approx(-40.0)


def test_matches_into_non_corresponding_instances_are_not_landmark_votes():
    map_inst = np.array([0, 0, 0, 1, 1, -1, -1, 0])
    query_inst = np.array([2, 2, 2, 3, 2, -1, 3, -1])
    pairs = corresponding_instances(map_inst, query_inst, min_shared=2)
    assert pairs == {0: 2}  # 1 -> 3 shares one match only (1 -> 2 would reuse query instance 2)
    weights = match_weights(map_inst, query_inst, pairs, landmark_weight=4.0, background_weight=0.5)
    assert weights.tolist() == [4.0, 4.0, 4.0, 1.0, 1.0, 0.5, 1.0, 1.0]


def test_instances_are_paired_one_to_one_by_shared_matches():
    # map 0 shares 3 with query 5 and 2 with query 6; map 1 shares 2 with query 5: the assignment maximising the
    # total (0 -> 6, 1 -> 5: 4) beats the greedy one (0 -> 5: 3).
    map_inst = np.array([0, 0, 0, 0, 0, 1, 1])
    query_inst = np.array([5, 5, 5, 6, 6, 5, 5])
    assert corresponding_instances(map_inst, query_inst, min_shared=2) == {0: 6, 1: 5}
    assert corresponding_instances(np.array([-1, -1]), np.array([0, -1]), min_shared=1) == {}


def test_points_take_the_most_confident_covering_detection():
    masks = box_masks([(0, 0, 50, 50), (20, 20, 80, 80)], h=100, w=100)
    det = Detections(np.array([0.3, 0.9]), np.zeros((2, 4)), masks)
    xy = np.array([[10.5, 10.5], [30.0, 30.0], [70.0, 70.0], [90.0, 5.0]])
    assert instance_of_points(xy, det).tolist() == [0, 1, 1, -1]
    assert instance_of_points(xy, None).tolist() == [-1, -1, -1, -1]


def test_weighted_voting_picks_the_heaviest_window_and_its_weighted_mean():
    dx = np.array([-40.0, -40.5, -39.5, 6.0, 7.0])
    assert histogram_vote(dx, 1.0, 4.0) == (pytest.approx(-40.0), 3)
    shift, votes = histogram_vote(dx, 1.0, 4.0, weights=np.array([0.5, 0.5, 0.5, 3.0, 1.0]))
    assert votes == 2 and shift == pytest.approx((3 * 6.0 + 7.0) / 4)
    with pytest.raises(ValueError, match="non-negative"):
        histogram_vote(dx, 1.0, 4.0, weights=-np.ones(5))
