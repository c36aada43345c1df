"""Co-observation: which keypoints of an image the other traversals of its place re-find, and under how many
conditions.

A deployment sees each place again and again under other light and seasons. A structure that local features re-find
in many of those traversals, and under several conditions, is a landmark the deployment has proved (the selection
rule of long-term localisation maps: Muehlfellner et al. 2016, Buerki et al. 2019). The evidence here uses no ground
truth: two images of a place are matched by a feature aligner's own rules, and a match counts only when it agrees
with the pair's consensus shift (the inliers of the aligner's histogram vote). A structure that moved between the
two traversals (a parked car, a person) gives matches off that consensus and so no evidence.

``co_observe`` is the scorer the persistent mask method (``landmarks.masks.persistent``) and a taught map's pruning
share. It takes the matcher as an argument (any object with the feature aligners' ``features``, ``match_pairs`` and
``vote``: ``landmarks.align.sift.FeatureMatchVote``), so this room never imports the aligners.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, Sequence

import numpy as np


class PairMatcher(Protocol):
    """What co-observation needs of a feature aligner (``landmarks.align.sift.FeatureMatchVote`` offers it)."""

    def features(self, img: np.ndarray, mask: np.ndarray | None = None) -> Any:
        """Keypoints (``.xy``: (N, 2) x, y) and descriptors of an image."""

    def match_pairs(self, map_f: Any, query_f: Any, width: int) -> tuple[np.ndarray, np.ndarray]:
        """``(query_idx, map_idx)`` of the accepted matches between two feature sets of images ``width`` wide."""

    def vote(self, dx: np.ndarray, width: int, weights: np.ndarray | None = None) -> Any:
        """The consensus shift of ``dx`` (``.shift_px``, ``.votes``, ``.ok``)."""


@dataclass(frozen=True)
class Observed:
    """One image's keypoints and their co-observation.

    xy: (N, 2) float keypoint positions (x, y) in pixels of the image the features were computed on.
    found_in: (N, T) bool; ``found_in[k, t]``: keypoint k was re-found, as an inlier of the pair's consensus shift,
    in traversal t of the place (column order: the ``others`` given to ``co_observe``; never the image's own).
    conditions: (T,) the condition label of each of those traversals (None: unlabelled).
    """

    xy: np.ndarray
    found_in: np.ndarray
    conditions: tuple[str | None, ...]

    @property
    def refound(self) -> np.ndarray:
        """(N,) int: in how many other traversals each keypoint was re-found."""
        return self.found_in.sum(axis=1)

    def distinct_conditions(self, own: str | None) -> np.ndarray:
        """(N,) int: how many distinct conditions saw each keypoint, the image's own (``own``) included."""
        labels = sorted({c for c in self.conditions if c is not None} | ({own} if own is not None else set()))
        if not labels:
            return np.ones(len(self.xy), np.int64)  # no labels: one (unknown) condition
        seen = np.zeros((len(self.xy), len(labels)), bool)
        for t, c in enumerate(self.conditions):
            if c is not None:
                seen[:, labels.index(c)] |= self.found_in[:, t]
        if own is not None:
            seen[:, labels.index(own)] = True
        return seen.sum(axis=1)


def consensus_inliers(matcher: PairMatcher, target_f: Any, other_f: Any, width: int, inlier_px: float,
                      min_votes: int) -> tuple[np.ndarray, float | None]:
    """The target keypoints re-found in the other image: indices into ``target_f`` whose match agrees with the pair's
    consensus shift within ``inlier_px`` pixels, and that shift (None and no inliers when the vote is undecided or
    has fewer than ``min_votes`` votes: a pair without a consensus is no evidence either way)."""
    qi, mi = matcher.match_pairs(target_f, other_f, width)  # target as the map side: dx = x(other) - x(target)
    if len(qi) == 0:
        return np.zeros(0, np.int64), None
    dx = other_f.xy[qi, 0].astype(np.float64) - target_f.xy[mi, 0]
    vote = matcher.vote(dx, width)
    if not vote.ok or vote.votes < min_votes:
        return np.zeros(0, np.int64), None
    keep = np.abs(dx - vote.shift_px) <= inlier_px
    return np.unique(mi[keep]), float(vote.shift_px)


def co_observe(matcher: PairMatcher, target_f: Any, others_f: Sequence[Any], conditions: Sequence[str | None],
               width: int, inlier_px: float, min_votes: int) -> Observed:
    """The co-observation of one image's features ``target_f`` by the other traversals' features ``others_f`` (one
    per traversal, labelled ``conditions``), all of images ``width`` pixels wide."""
    if len(others_f) != len(conditions):
        raise ValueError(f"{len(others_f)} other traversals but {len(conditions)} condition labels")
    xy = np.asarray(target_f.xy, np.float64).reshape(-1, 2)
    found = np.zeros((len(xy), len(others_f)), bool)
    for t, other in enumerate(others_f):
        idx, _ = consensus_inliers(matcher, target_f, other, width, inlier_px, min_votes)
        found[idx, t] = True
    return Observed(xy, found, tuple(conditions))


def persistent(observed: Observed, own: str | None, min_refound: float, min_conditions: int) -> np.ndarray:
    """(N,) bool: the keypoints the place's other traversals prove.

    min_refound: the fraction of the other traversals that must re-find a keypoint (at least one of them).
    min_conditions: the distinct conditions (the image's own included) that must see it, capped at the number of
    conditions the place was seen under (a place seen under one condition cannot give that evidence).
    """
    n_other = observed.found_in.shape[1]
    if n_other == 0 or not len(observed.xy):
        return np.zeros(len(observed.xy), bool)
    need = max(1, int(np.ceil(min_refound * n_other - 1e-9)))
    available = len({c for c in observed.conditions if c is not None} | ({own} if own is not None else set()))
    need_conditions = min(min_conditions, max(1, available))
    return (observed.refound >= need) & (observed.distinct_conditions(own) >= need_conditions)
