"""A recorded repeat against a route map, frame by frame in time order, as the robot would have run it.

Each frame is aligned with the taught place nearest its odometry distance (``RouteMap.repeat``). Offline, every
frame is aligned. In real time, frames arrive at their stamps and the aligner takes the newest one each time it is
free: a frame that arrives while it is busy waits, and is dropped when a newer one arrives before the aligner is
free (a camera driver's queue of one). Latency is from a frame's arrival to its result, waiting included; the
compute time is measured on this machine (``clock``), so the drops are what this CPU would drop. With several
aligners (``replicas``: frames in flight, one per core), a frame goes to the first aligner free.

With ground truth (a frame's ``gt_px``) each aligned frame is scored as the study scores a pair (``error_px``).
Without it, a frame is ``flagged`` when its vote support falls below what the map predicts for a good repeat: the
``alpha`` quantile of the map's own neighbour alignments (:func:`self_support`; ``alpha`` = 0.05: a good frame is
flagged one time in twenty when it resembles its place as much as neighbouring places resemble each other), pooled
over the map or per place (:func:`place_thresholds`).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from landmarks.align.base import repeat as repeat_taught
from landmarks.navigation.borrowing import map_borrowing
from landmarks.navigation.route_map import RouteMap


@dataclass(frozen=True)
class RecordedFrame:
    """One camera frame of a recording: its UNIX stamp, odometry distance (m) from the start, a function that gives
    the image ready for the map (rectified, evaluation resolution: decoding counts as the robot's work), and the
    ground-truth shift against the map image of its place (NaN: none)."""

    time: float
    distance_m: float
    image: Callable[[], np.ndarray]
    gt_px: float = math.nan


@dataclass(frozen=True)
class FrameResult:
    """What the repeat did with one frame; ``aligned`` False for a frame dropped in real time (no alignment)."""

    index: int
    time: float
    distance_m: float
    aligned: bool
    place: str = ""
    shift_px: float = math.nan
    votes: int = 0
    ok: bool = False
    latency_s: float = math.nan
    compute_s: float = math.nan
    gt_px: float = math.nan
    flagged: bool = False

    @property
    def error_px(self) -> float:
        return abs(self.shift_px - self.gt_px) if self.aligned else math.nan


def neighbour_support(route: RouteMap) -> dict[str, np.ndarray]:
    """Per place, in path order: the votes of its taught side against each neighbouring place's image (i with i-1
    and i+1): what a frame between two places gets from its nearest place when nothing has changed."""
    keys = [p.key for p in route.places]
    support = {}
    for i, key in enumerate(keys):
        votes = []
        for j in (i - 1, i + 1):
            if 0 <= j < len(keys):
                query_det = route.map_detections(keys[j]) if route.detector is not None else None
                votes.append(repeat_taught(route.aligner, route.taught[key], route.images[keys[j]], query_det).votes)
        support[key] = np.asarray(votes, dtype=float)
    return support


def pooled(support: Mapping[str, np.ndarray]) -> np.ndarray:
    """Every place's :func:`neighbour_support` in one array, in path order."""
    return np.concatenate([*support.values(), np.zeros(0)])


def self_support(route: RouteMap) -> np.ndarray:
    """The map's self-support: :func:`neighbour_support` :func:`pooled`."""
    return pooled(neighbour_support(route))


def support_threshold(support: Sequence[float], alpha: float) -> float:
    """The ``alpha`` quantile of the map's self-support (0 for a map of one place)."""
    return float(np.quantile(support, alpha)) if len(support) else 0.0


def place_thresholds(support: Mapping[str, np.ndarray], alpha: float) -> dict[str, float]:
    """A threshold per place: ``c`` times the mean of its :func:`neighbour_support`, where ``c`` is the ``alpha``
    quantile of how far one neighbour's support falls below the other's (their ratio, both ways, over the places
    with two neighbours). Places differ in how much texture they share with their neighbours; a pooled quantile
    (:func:`support_threshold`) is set by the weakest places, so a strong place's lost frame passes. The ratio of
    two noisy supports spreads wider than a support around its place's mean, so a good frame falls below its
    place's threshold at most about ``alpha`` of the time. Without a place of two neighbours (a map of fewer than
    3 places), the pooled threshold for every place."""
    ratios = [r for v in support.values() if len(v) == 2 and v.min() > 0 for r in (v[0] / v[1], v[1] / v[0])]
    if not ratios:
        every = support_threshold(pooled(support), alpha)
        return {key: every for key in support}
    c = float(np.quantile(ratios, alpha))
    return {key: c * float(v.mean()) if len(v) else 0.0 for key, v in support.items()}


def replay(route: RouteMap, frames: Iterable[RecordedFrame], *, realtime: bool = False,
           threshold: float | Mapping[str, float] | None = None, clock: Callable[[], float] = time.perf_counter,
           progress: Callable[[int], None] | None = None, replicas: Sequence[RouteMap] = ()) -> list[FrameResult]:
    """Every frame's result in time order (see the module docstring); ``threshold``: the vote support below which
    an aligned frame is flagged, one for all places or one per place key (:func:`place_thresholds`; None: no flags).

    replicas: more copies of ``route`` (``RouteMap.load`` of the same file), one more frame in flight each: the
        robot then has ``1 + len(replicas)`` aligners, and a frame goes to the first one free. Every frame is then
        aligned first, all aligners busy at once (threads; the caller gives each its share of the cores, e.g.
        ``realtime.one_thread_per_frame``), so each frame's compute time is measured under the contention of a
        full pipeline; the schedule (which frames a real-time robot drops, each one's latency) is then laid over
        those times; frames are read from the recording one at a time. With no replicas, a frame is aligned when
        the schedule reaches it, alone on the machine.
    """
    frames = sorted(frames, key=lambda f: f.time)
    if not frames:
        return []
    start = frames[0].time
    results: list[FrameResult | None] = [None] * len(frames)

    read_lock = threading.Lock()  # a recording's reader (one bag file handle) need not be thread-safe

    def align(i: int, on: RouteMap) -> tuple[object, float]:
        frame = frames[i]
        t = clock()
        with read_lock:
            image = frame.image()
        out = on.repeat(image, frame.distance_m)
        compute = clock() - t
        if progress is not None:
            progress(1)
        return out, compute

    aligned = map_borrowing(align, range(len(frames)), [route, *replicas]) if replicas else None

    def process(i: int, begin: float) -> float:
        out, compute = aligned[i] if aligned is not None else align(i, route)
        finish = begin + compute
        frame, a = frames[i], out.alignment
        below = threshold[out.place.key] if isinstance(threshold, Mapping) else threshold
        results[i] = FrameResult(i, frame.time, frame.distance_m, True, out.place.key, float(a.shift_px),
                                 int(a.votes), bool(a.ok), finish - (frame.time - start), compute, frame.gt_px,
                                 below is not None and a.votes < below)
        return finish

    def drop(i: int) -> None:
        results[i] = _dropped(frames, i)
        if progress is not None and aligned is None:
            progress(1)

    free_at, waiting = [-math.inf] * (1 + len(replicas)), None  # when each aligner is next free
    for i, frame in enumerate(frames):
        arrival = frame.time - start
        first = min(range(len(free_at)), key=free_at.__getitem__)
        if realtime and waiting is not None and arrival >= free_at[first]:
            free_at[first] = process(waiting, free_at[first])  # the newest frame that came while all were busy
            waiting = None
            first = min(range(len(free_at)), key=free_at.__getitem__)
        if realtime and arrival < free_at[first]:
            if waiting is not None:  # superseded before an aligner was free: dropped
                drop(waiting)
            waiting = i
            continue
        free_at[first] = process(i, max(arrival, free_at[first]))
    if waiting is not None:
        first = min(range(len(free_at)), key=free_at.__getitem__)
        process(waiting, free_at[first])
    return [r for r in results if r is not None]


def _dropped(frames: Sequence[RecordedFrame], i: int) -> FrameResult:
    f = frames[i]
    return FrameResult(i, f.time, f.distance_m, False, gt_px=f.gt_px)


def summary(results: Sequence[FrameResult], aligners: int = 1) -> dict:
    """Counts, latency (median, p95, max) of the aligned frames, and with ground truth their error (mean, median,
    share over 10 px); the flagged frames. ``frames_per_s``: what ``aligners`` frames in flight sustain, each
    frame taking its measured compute time (``replay``'s ``replicas``: ``aligners`` is ``1 + len(replicas)``)."""
    aligned = [r for r in results if r.aligned]
    latency = np.array([r.latency_s for r in aligned])
    out = {"frames": len(results), "aligned": len(aligned), "dropped": len(results) - len(aligned),
           "flagged": sum(r.flagged for r in aligned), "undecided": sum(not r.ok for r in aligned)}
    if len(latency):
        out.update(latency_median_s=float(np.median(latency)), latency_p95_s=float(np.quantile(latency, 0.95)),
                   latency_max_s=float(latency.max()),
                   frames_per_s=float(aligners / np.mean([r.compute_s for r in aligned])))
    errors = np.array([r.error_px for r in aligned if math.isfinite(r.gt_px)])
    if len(errors):
        out.update(scored=len(errors), mean_error_px=float(errors.mean()), median_error_px=float(np.median(errors)),
                   share_over_10px=float((errors > 10).mean()))
    return out
