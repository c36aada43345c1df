"""The baseline aligners against the map, hour by hour: how hard a dataset's appearance change is (issue 17).

Every traversal's image of each place is aligned with the map traversal's image of that place (every pair of the
rectified artifact, not only the evaluation pairs), the map side once per map image at teach time as the align
stage does, with images at the evaluation width (``Rectified.eval_image``). The ground truth is the dataset's own,
per pair (``Rectified.pairs``: pixels at the evaluation width). The errors are tabulated per query traversal (its
local hour and light condition, from its first image's record) and over same- and cross-condition pairs and per
query condition (each pair's labels, from its images' records): mean and median absolute error and failure rate
(an undecided aligner's fallback shift 0 is scored like any estimate).

- :func:`places_every`: the pairs of every k-th place (quick tuning runs).
- :func:`align_by_place`: every pair through each aligner, places spread over joblib workers (:class:`PairErrors`).
- :func:`by_hour`: the tables (:class:`ByHour`); :func:`by_hour_markdown` renders them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from tqdm import tqdm

from landmarks.align.base import repeat, teach
from landmarks.data.records import ImageRecord, Pair
from landmarks.evaluate.errors import Scores, score
from landmarks.evaluate.tables import to_markdown

QUERY_CONDITIONS = ("day", "twilight", "night")  # the sun's labels first, in this order (landmarks.data.conditions)
SCORE_FIELDS = ("n_pairs", "n_undecided", "n_failures", "mean_error_px", "median_error_px", "failure_rate")


class EvaluationImages(Protocol):
    """What the study reads of a rectified dataset (``landmarks.artifacts.rectified.Rectified``); it must pickle
    (joblib's workers read the images themselves)."""

    def eval_image(self, image_id: str) -> np.ndarray: ...


def hour_of(time: float) -> float:
    """The local hour of a record's UNIX ``time`` (the synthetic world's solar time is UTC: ``utc_offset_h`` 0)."""
    return float(time) / 3600.0 % 24.0


def places_every(pairs: Sequence[Pair], place_of: Mapping[str, int], every: int) -> list[Pair]:
    """The pairs whose (map image's) place is every ``every``-th of the sorted places, the first kept."""
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    kept = set(sorted({place_of[p.map_id] for p in pairs})[::every])
    return [p for p in pairs if place_of[p.map_id] in kept]


@dataclass(frozen=True)
class PairErrors:
    """Each aligner's estimate and absolute error per pair (``pair_ids`` order; pixels at the evaluation width)."""

    pair_ids: np.ndarray
    gt: np.ndarray
    estimate: dict[str, np.ndarray]
    ok: dict[str, np.ndarray]

    def errors(self, name: str) -> np.ndarray:
        return np.abs(self.estimate[name] - self.gt)


def _align_place(images: EvaluationImages, pairs: list[Pair], aligners: Mapping[str, object],
                 single_thread: bool) -> list[tuple[int, dict[str, tuple[float, bool]]]]:
    """One place's pairs through every aligner: the map image taught once per aligner, each query repeated."""
    if single_thread:  # a joblib worker: one OpenCV thread each, the workers share the cores
        import cv2

        cv2.setNumThreads(1)
    taught: dict[str, dict[str, object]] = {}
    out = []
    for p in pairs:
        if p.map_id not in taught:
            img = images.eval_image(p.map_id)
            taught[p.map_id] = {n: teach(a, img, None) for n, a in aligners.items()}
        query = images.eval_image(p.query_id)
        found = {}
        for n, a in aligners.items():
            result = repeat(a, taught[p.map_id][n], query, None)
            found[n] = (float(result.shift_px), bool(result.ok))
        out.append((p.pair_id, found))
    return out


def align_by_place(images: EvaluationImages, pairs: Sequence[Pair], place_of: Mapping[str, int],
                   aligners: Mapping[str, object], *, n_jobs: int, desc: str = "baseline by hour") -> PairErrors:
    """Every pair through each of ``aligners`` (objects of ``landmarks.align.base``'s protocol, without detections;
    they must pickle), one joblib task per place (``n_jobs`` workers; 1: in this process), with a tqdm bar over the
    places. Rows in the order of ``pairs``."""
    by_place: dict[int, list[Pair]] = {}
    for p in pairs:
        by_place.setdefault(place_of[p.map_id], []).append(p)
    work = [delayed(_align_place)(images, chunk, aligners, n_jobs != 1) for _, chunk in sorted(by_place.items())]
    found: dict[int, dict[str, tuple[float, bool]]] = {}
    for part in tqdm(Parallel(n_jobs=n_jobs, return_as="generator")(work), total=len(work), desc=desc,
                     unit="place", leave=False):
        found.update(part)
    names = list(aligners)
    return PairErrors(
        pair_ids=np.array([p.pair_id for p in pairs], dtype=int),
        gt=np.array([p.gt_px for p in pairs], dtype=float),
        estimate={n: np.array([found[p.pair_id][n][0] for p in pairs], dtype=float) for n in names},
        ok={n: np.array([found[p.pair_id][n][1] for p in pairs], dtype=bool) for n in names},
    )


@dataclass(frozen=True)
class Traversal:
    """A query traversal: its local hour and light condition (its first image's), and each aligner's errors."""

    traversal: int
    hour: float
    condition: str
    summaries: dict[str, Scores]

    def to_dict(self) -> dict:
        return {"traversal": self.traversal, "hour": self.hour, "condition": self.condition,
                "combinations": {n: _fields(s) for n, s in self.summaries.items()}}


@dataclass(frozen=True)
class Group:
    """A set of pairs (same condition, cross condition, one query condition) and each aligner's errors on it."""

    label: str
    summaries: dict[str, Scores]

    def to_dict(self) -> dict:
        return {"label": self.label, "combinations": {n: _fields(s) for n, s in self.summaries.items()}}


@dataclass(frozen=True)
class ByHour:
    """The study's tables: per query traversal (by hour of the schedule), then per group of pairs."""

    dataset: str
    combinations: tuple[str, ...]
    map_traversals: tuple[Traversal, ...]
    n_places: int
    n_pairs: int
    width: float
    failure_px: float
    reference_width: float
    threshold_px: float
    traversals: tuple[Traversal, ...]
    groups: tuple[Group, ...]

    def to_dict(self) -> dict:
        return {"dataset": self.dataset, "combinations": list(self.combinations),
                "map_traversals": [{"traversal": t.traversal, "hour": t.hour, "condition": t.condition}
                                   for t in self.map_traversals],
                "n_places": self.n_places, "n_pairs": self.n_pairs, "eval_width": self.width,
                "failure_px": self.failure_px, "reference_width": self.reference_width,
                "threshold_px": self.threshold_px,
                "traversals": [t.to_dict() for t in self.traversals], "groups": [g.to_dict() for g in self.groups]}


def traversal_light(records: Sequence[ImageRecord], conditions: Mapping[str, str] | None) -> dict[int, tuple]:
    """traversal -> (local hour, condition) of its first image (earliest time; condition "n/a" unlabelled)."""
    first: dict[int, ImageRecord] = {}
    for r in records:
        if r.traversal not in first or (r.time, r.place) < (first[r.traversal].time, first[r.traversal].place):
            first[r.traversal] = r
    return {t: (hour_of(r.time), (conditions or {}).get(r.image_id, "n/a")) for t, r in sorted(first.items())}


def by_hour(errors: PairErrors, pairs: Sequence[Pair], records: Sequence[ImageRecord],
            conditions: Mapping[str, str] | None, *, threshold_px: float, failure_px: float, reference_width: float,
            width: float, dataset: str) -> ByHour:
    """The tables of :func:`align_by_place`'s ``errors`` on ``pairs`` (the same order).

    ``records``: every image's record (place, traversal, time); ``conditions``: image id -> light condition (None:
    no labels, then no group but all pairs); ``threshold_px``: the failure threshold at ``width``."""
    by_id = {r.image_id: r for r in records}
    light = traversal_light(records, conditions)
    cond = conditions or {}
    query_t = np.array([by_id[p.query_id].traversal for p in pairs])
    map_c = np.array([cond.get(p.map_id, "n/a") for p in pairs])
    query_c = np.array([cond.get(p.query_id, "n/a") for p in pairs])
    names = list(errors.estimate)

    def summaries(keep: np.ndarray) -> dict[str, Scores]:
        return {n: score(errors.estimate[n][keep], errors.gt[keep], combination=n, ok=errors.ok[n][keep],
                         threshold_px=threshold_px) for n in names}

    traversals = tuple(Traversal(int(t), *light[int(t)], summaries(query_t == t)) for t in sorted(set(query_t)))
    groups = [Group("all", summaries(np.ones(len(pairs), bool)))]
    if conditions is not None:
        cross = map_c != query_c
        groups += [Group(label, summaries(keep)) for label, keep in
                   (("same condition", ~cross), ("cross condition", cross)) if keep.any()]
        labels = [c for c in QUERY_CONDITIONS if c in set(query_c)] + sorted(set(query_c) - set(QUERY_CONDITIONS))
        groups += [Group(f"query {c}", summaries(query_c == c)) for c in labels]
    map_ts = sorted({by_id[p.map_id].traversal for p in pairs})
    return ByHour(dataset=dataset, combinations=tuple(names),
                  map_traversals=tuple(Traversal(t, *light[t], {}) for t in map_ts),
                  n_places=len({by_id[p.map_id].place for p in pairs}), n_pairs=len(pairs), width=float(width),
                  failure_px=float(failure_px), reference_width=float(reference_width),
                  threshold_px=float(threshold_px), traversals=traversals, groups=tuple(groups))


def _fields(s: Scores) -> dict:
    return {k: v for k, v in s.to_dict().items() if k in SCORE_FIELDS}


def _cells(summaries: Mapping[str, Scores], names: Sequence[str]) -> dict:
    out = {}
    for n in names:
        s = summaries[n]
        out.update({f"{n} mean px": f"{s.mean_error_px:.1f}", f"{n} median px": f"{s.median_error_px:.1f}",
                    f"{n} failures %": f"{100 * s.failure_rate:.1f}"})
    return out


def by_hour_frames(result: ByHour) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(per query traversal, per group) tables, cells formatted."""
    names = result.combinations
    per_t = pd.DataFrame([{"traversal": t.traversal, "hour": f"{t.hour:05.2f}", "condition": t.condition,
                           "pairs": t.summaries[names[0]].n_pairs, **_cells(t.summaries, names)}
                          for t in result.traversals]).set_index("traversal")
    per_g = pd.DataFrame([{"pairs of": g.label, "pairs": g.summaries[names[0]].n_pairs, **_cells(g.summaries, names)}
                          for g in result.groups]).set_index("pairs of")
    return per_t, per_g


def by_hour_markdown(result: ByHour) -> str:
    """``baseline_by_hour.md``: what was aligned, the table per query traversal, then per group of pairs."""
    maps = ", ".join(f"traversal {t.traversal} ({t.hour:05.2f} h, {t.condition})" for t in result.map_traversals)
    per_t, per_g = by_hour_frames(result)
    return "\n".join([
        f"# The baselines against the map, hour by hour: {result.dataset}", "",
        f"- combinations: {', '.join(f'`{n}`' for n in result.combinations)} (aligners of conf/aligner/ without "
        "detections)",
        f"- {result.n_places} places, {result.n_pairs} pairs: every traversal's image of a place against the map's, "
        f"map {maps}",
        f"- errors in px at {result.width:g} px wide (the dataset's ground truth); failure: error over "
        f"{result.failure_px:g} px at {result.reference_width:g} px wide ({result.threshold_px:g} px here); an "
        "undecided aligner's shift 0 is scored like any estimate",
        "- a traversal's hour and light condition are its first image's; a pair is cross-condition when its map and "
        "query images' conditions differ", "",
        "## Per query traversal", "", to_markdown(per_t),
        "## Same and cross condition", "", to_markdown(per_g),
    ])
