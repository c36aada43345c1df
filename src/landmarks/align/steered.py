"""Landmark-steered SIFT (beyond the study): the landmarks decide how much each feature match may vote.

``fused`` trusts a landmark aligner's coarse shift and lets SIFT refine it inside a window: a wrong window
misleads it. Here no landmark aligner proposes a shift. The baseline's SIFT matches (whole images, its matching
rule and vertical limit) all vote, but with weights the landmark detections give them:

1. Each keypoint belongs to the detection whose mask covers it (the most confident one where masks overlap), or to
   none.
2. Instances correspond where the matches say so: ``shared[i, j]`` counts the matches from map instance ``i`` to
   query instance ``j``; a one-to-one assignment maximising the shared matches (Hungarian,
   ``scipy.optimize.linear_sum_assignment``) pairs the instances, and a pair needs ``min_shared`` matches.
   Detections carry no class, so this is what "the same landmark" can mean between two images.
3. A match whose two ends fall in corresponding instances votes ``landmark_weight``; a match with both ends outside
   every detection votes ``background_weight``; any other match (one end in a detection, or ends in
   non-corresponding instances) votes 1.
4. Weighted histogram voting (``landmarks.align.voting``) gives the shift: a few consistent landmark matches can
   outvote a larger cluster of background matches (foliage, a lit facade that changed), and the features keep
   their precision.

Without detections in either image every match is background, all weights are equal and the result is the
baseline's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from landmarks.align.base import Alignment, TeachRepeat
from landmarks.align.regions import has_detections
from landmarks.align.sift import SiftAligner, SiftFeatures
from landmarks.types.detections import Detections


def instance_of_points(xy: np.ndarray, det: Detections | None) -> np.ndarray:
    """(N,) index of the detection whose mask covers each point ``(x, y)`` (pixels; rounded down), -1 where none
    does. Where masks overlap, the most confident detection wins (ties: the lower index)."""
    out = np.full(len(xy), -1, np.int64)
    if not has_detections(det) or len(xy) == 0:
        return out
    h, w = det.image_shape
    cols = np.clip(np.floor(xy[:, 0]).astype(np.int64), 0, w - 1)
    rows = np.clip(np.floor(xy[:, 1]).astype(np.int64), 0, h - 1)
    for k in np.argsort(-det.scores, kind="stable")[::-1]:  # least confident first: the most confident writes last
        out[det.masks[k][rows, cols]] = k
    return out


def corresponding_instances(map_inst: np.ndarray, query_inst: np.ndarray, min_shared: int) -> dict[int, int]:
    """Map instance -> query instance, one to one, maximising the matches they share.

    map_inst, query_inst: (K,) instance index of each match's map and query end (-1: outside every detection).
    A pair is kept when it shares at least ``min_shared`` matches.
    """
    both = (map_inst >= 0) & (query_inst >= 0)
    if not both.any():
        return {}
    m_ids, m_idx = np.unique(map_inst[both], return_inverse=True)
    q_ids, q_idx = np.unique(query_inst[both], return_inverse=True)
    shared = np.zeros((len(m_ids), len(q_ids)), np.int64)
    np.add.at(shared, (m_idx, q_idx), 1)
    rows, cols = linear_sum_assignment(shared, maximize=True)
    return {int(m_ids[r]): int(q_ids[c]) for r, c in zip(rows, cols) if shared[r, c] >= min_shared}


def match_weights(map_inst: np.ndarray, query_inst: np.ndarray, pairs: dict[int, int],
                  landmark_weight: float, background_weight: float) -> np.ndarray:
    """(K,) vote weight of each match: ``landmark_weight`` where its ends lie in corresponding instances
    (``pairs``), ``background_weight`` where both lie outside every detection, 1 otherwise."""
    weights = np.ones(len(map_inst))
    weights[(map_inst < 0) & (query_inst < 0)] = background_weight
    partner = np.array([pairs.get(int(i), -2) for i in map_inst], np.int64) if len(map_inst) else np.zeros(0, int)
    weights[(map_inst >= 0) & (partner == query_inst)] = landmark_weight
    return weights


@dataclass(frozen=True, kw_only=True)
class SteeredAligner(TeachRepeat):
    """Landmark-steered SIFT. fine: the baseline's SIFT aligner (extraction, matching, vertical limit, voting
    window; conf/aligner/sift.yaml). landmark_weight, background_weight: vote weights of a match between
    corresponding instances and of a match outside every detection (other matches: 1). min_shared: matches two
    instances must share to correspond. ``votes`` of the result: the matches in the winning window."""

    uses_detections = True

    fine: SiftAligner
    landmark_weight: float
    background_weight: float
    min_shared: int

    def __post_init__(self) -> None:
        if not (self.landmark_weight > 0 and self.background_weight > 0):
            raise ValueError("landmark_weight and background_weight must be positive")
        if self.min_shared < 1:
            raise ValueError(f"min_shared must be at least 1, got {self.min_shared}")

    def teach(self, map_img: np.ndarray, map_det: Detections | None = None) -> tuple[SiftFeatures, np.ndarray]:
        """The map image's SIFT features and the instance of each keypoint, computed once at teach time."""
        map_f = self.fine.teach(map_img)
        return map_f, instance_of_points(map_f.xy, map_det)

    def repeat(self, taught: tuple[SiftFeatures, np.ndarray], query_img: np.ndarray,
               query_det: Detections | None = None) -> Alignment:
        map_f, map_inst = taught
        return self.vote_features(map_f, map_inst, self.fine.features(query_img), query_det, query_img.shape[1])

    def vote_features(self, map_f: SiftFeatures, map_inst: np.ndarray, query_f: SiftFeatures,
                      query_det: Detections | None, width: int) -> Alignment:
        """Match two feature sets (images ``width`` pixels wide), weight each match by the landmarks, vote."""
        qi, mi = self.fine.match_pairs(map_f, query_f, width)
        dx = query_f.xy[qi, 0].astype(np.float64) - map_f.xy[mi, 0]
        m_inst, q_inst = map_inst[mi], instance_of_points(query_f.xy, query_det)[qi]
        pairs = corresponding_instances(m_inst, q_inst, self.min_shared)
        weights = match_weights(m_inst, q_inst, pairs, self.landmark_weight, self.background_weight)
        return self.fine.vote(dx, width, weights)
