"""A recorded repeat against a route map, frame by frame in time order, as the robot would have run it.

Each frame is aligned with the taught place nearest its odometry distance (``RouteMap.repeat``). Offline, every
frame is aligned. In real time, frames arrive at their stamps and the aligner takes the newest one each time it is
free: a frame that arrives while it is busy waits, and is dropped when a newer one arrives before the aligner is
free (a camera driver's queue of one). Latency is from a frame's arrival to its result, waiting included; the
compute time is measured on this machine (``clock``), so the drops are what this CPU would drop.

With ground truth (a frame's ``gt_px``) each aligned frame is scored as the study scores a pair (``error_px``).
Without it, a frame is ``flagged`` when its vote support falls below what the map predicts for a good repeat: the
``alpha`` quantile of the map's own neighbour alignments (:func:`self_support`; ``alpha`` = 0.05: a good frame is
flagged one time in twenty when it resembles its place as much as neighbouring places resemble each other).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from landmarks.align.base import repeat as repeat_taught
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


def self_support(route: RouteMap) -> np.ndarray:
    """The votes of each map image aligned, as a query, with each neighbouring place's taught side (i with i-1 and
    i+1): what a frame between two places gets from its nearest place when nothing has changed."""
    keys = [p.key for p in route.places]
    votes = []
    for i, key in enumerate(keys):
        for j in (i - 1, i + 1):
            if 0 <= j < len(keys):
                query_det = route.map_detections(keys[j]) if route.detector is not None else None
                votes.append(repeat_taught(route.aligner, route.taught[key], route.images[keys[j]], query_det).votes)
    return np.asarray(votes, dtype=float)


def support_threshold(support: Sequence[float], alpha: float) -> float:
    """The ``alpha`` quantile of the map's self-support (0 for a map of one place)."""
    return float(np.quantile(support, alpha)) if len(support) else 0.0


def replay(route: RouteMap, frames: Iterable[RecordedFrame], *, realtime: bool = False,
           threshold: float | None = None, clock: Callable[[], float] = time.perf_counter,
           progress: Callable[[int], None] | None = None) -> list[FrameResult]:
    """Every frame's result in time order (see the module docstring); ``threshold``: the vote support below which
    an aligned frame is flagged (None: no flags)."""
    frames = sorted(frames, key=lambda f: f.time)
    if not frames:
        return []
    start = frames[0].time
    results: list[FrameResult | None] = [None] * len(frames)

    def process(i: int, begin: float) -> float:
        frame = frames[i]
        t = clock()
        out = route.repeat(frame.image(), frame.distance_m)
        compute = clock() - t
        finish = begin + compute
        a = out.alignment
        results[i] = FrameResult(i, frame.time, frame.distance_m, True, out.place.key, float(a.shift_px),
                                 int(a.votes), bool(a.ok), finish - (frame.time - start), compute, frame.gt_px,
                                 threshold is not None and a.votes < threshold)
        if progress is not None:
            progress(1)
        return finish

    free_at, waiting = -math.inf, None
    for i, frame in enumerate(frames):
        arrival = frame.time - start
        if realtime and waiting is not None and arrival >= free_at:
            free_at = process(waiting, free_at)  # the newest frame that came while the aligner was busy
            waiting = None
        if realtime and arrival < free_at:
            if waiting is not None:  # superseded before the aligner was free: dropped
                results[waiting] = _dropped(frames, waiting)
                if progress is not None:
                    progress(1)
            waiting = i
            continue
        free_at = process(i, max(arrival, free_at))
    if waiting is not None:
        process(waiting, free_at)
    return [r for r in results if r is not None]


def _dropped(frames: Sequence[RecordedFrame], i: int) -> FrameResult:
    f = frames[i]
    return FrameResult(i, f.time, f.distance_m, False, gt_px=f.gt_px)


def summary(results: Sequence[FrameResult]) -> dict:
    """Counts, latency (median, p95, max) of the aligned frames, and with ground truth their error (mean, median,
    share over 10 px); the flagged frames."""
    aligned = [r for r in results if r.aligned]
    latency = np.array([r.latency_s for r in aligned])
    out = {"frames": len(results), "aligned": len(aligned), "dropped": len(results) - len(aligned),
           "flagged": sum(r.flagged for r in aligned), "undecided": sum(not r.ok for r in aligned)}
    if len(latency):
        out.update(latency_median_s=float(np.median(latency)), latency_p95_s=float(np.quantile(latency, 0.95)),
                   latency_max_s=float(latency.max()))
    errors = np.array([r.error_px for r in aligned if math.isfinite(r.gt_px)])
    if len(errors):
        out.update(scored=len(errors), mean_error_px=float(errors.mean()), median_error_px=float(np.median(errors)),
                   share_over_10px=float((errors > 10).mean()))
    return out
