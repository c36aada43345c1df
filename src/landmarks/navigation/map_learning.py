"""A taught map that learns from its repeats: keep the map features the robot's later runs re-found.

A map taught once keeps every feature of its images: the lamp post, but also the cloud, the shadow and the parked
car. Each repeat shows which of them come back. :func:`learn_from_repeats` aligns every place's taught features
with the views of that place from other runs (a repeat's frame nearest the place), and keeps the features that
those runs re-found as inliers of their consensus shift, in enough runs and under enough distinct conditions: the
co-observation rule of the persistent mask method (``landmarks.masks.coobservation``), applied to a map's own
features. It needs no ground truth: the evidence is each pair's own vote. A place whose evidence keeps fewer than
``min_kept`` features is left as taught (too little evidence to prune it safely).

This is what the stroll_bearnav issue 45 asks for (pre-filter the map by what the last runs re-found), with the
selection rule of Muehlfellner et al. (2016) and Buerki et al. (2019).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from landmarks.align.features.base import Features
from landmarks.masks.coobservation import co_observe, persistent
from landmarks.navigation.route_map import RouteMap


@dataclass(frozen=True)
class LearningRule:
    """What a map feature must show to be kept.

    inlier_px: a re-found match agrees with its pair's consensus shift within this many pixels (of the map images).
    min_votes: a pair whose vote has fewer votes has no consensus: no evidence either way.
    min_refound: the fraction of the runs that must re-find a feature (at least one).
    min_conditions: the distinct conditions that must see it, the map's own included (capped at those available).
    min_kept: a place keeping fewer features than this is left as taught.
    """

    inlier_px: float
    min_votes: int
    min_refound: float
    min_conditions: int
    min_kept: int


@dataclass(frozen=True)
class Learned:
    """The learned map and, per place key, how many taught features it had and kept (``kept`` equal to ``taught``
    where the place was left as taught)."""

    route: RouteMap
    taught: dict[str, int]
    kept: dict[str, int]

    @property
    def kept_fraction(self) -> float:
        total = sum(self.taught.values())
        return sum(self.kept.values()) / total if total else 1.0


def learn_from_repeats(route: RouteMap, runs: Sequence[Mapping[str, np.ndarray]], conditions: Sequence[str | None],
                       own_condition: str | None, rule: LearningRule) -> Learned:
    """``route`` with each place's taught features reduced to those ``runs`` re-found (see the module docstring).

    runs: one mapping per repeat run, place key -> that run's view of the place (RGB uint8 at the map's evaluation
        resolution); a run may miss places.
    conditions: each run's condition label (None: unlabelled); own_condition: the teach run's.
    The route's aligner must be a local-feature one (its taught side ``Features``: SIFT, XFeat, ALIKED); the
    route itself is left unchanged.
    """
    if len(runs) != len(conditions):
        raise ValueError(f"{len(runs)} runs but {len(conditions)} condition labels")
    aligner = route.aligner
    taught, before, after = {}, {}, {}
    for place in route.places:
        key = place.key
        features = route.taught[key]
        if not isinstance(features, Features):
            raise TypeError(f"place {key}: the map's taught side is a {type(features).__name__}, not local "
                             "features; only a local-feature aligner's map can learn from its repeats")
        seen = [(run[key], c) for run, c in zip(runs, conditions) if key in run]
        others = [aligner.features(image) for image, _ in seen]
        width = route.images[key].shape[1]
        observed = co_observe(aligner, features, others, [c for _, c in seen], width, rule.inlier_px, rule.min_votes)
        keep = persistent(observed, own_condition, rule.min_refound, rule.min_conditions)
        if keep.sum() < rule.min_kept:
            keep = np.ones(len(features.xy), bool)
        taught[key] = Features(features.xy[keep], features.desc[keep])
        before[key], after[key] = len(features.xy), int(keep.sum())
    info = dict(route.info)
    info["provenance"] = {**info.get("provenance", {}), "learned_from": {
        "runs": len(runs), "conditions": sorted({c for c in conditions if c is not None}),
        "rule": dataclasses.asdict(rule)}}
    learned = dataclasses.replace(route, taught=taught, info=info, detections=dict(route.detections))
    return Learned(learned, before, after)
