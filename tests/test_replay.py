"""A recorded repeat replayed against a route map (issue 35): offline every frame is aligned; in real time a slow
aligner drops the frames it cannot keep up with, and says how many; scored with ground truth; flagged without."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from test_route_map import sift_spec, taught, view

from landmarks.align.base import Alignment, TaughtMap
from landmarks.navigation.replay import (
    RecordedFrame,
    place_thresholds,
    pooled,
    replay,
    self_support,
    summary,
    support_threshold,
)


def frames(n: int, hz: float, shift: int = 4, spacing_m: float = 2.0, places: int = 4):
    """n frames at ``hz`` along the taught path, each the view of its nearest place moved by ``shift`` px."""
    out = []
    for i in range(n):
        d = (i / max(n - 1, 1)) * spacing_m * (places - 1)
        place = int(round(d / spacing_m))
        out.append(RecordedFrame(1_650_000_000.0 + i / hz, d, lambda p=place: view(p, shift), float(shift)))
    return out


class Slow:
    """An aligner that takes ``seconds`` a frame (and finds nothing)."""

    uses_detections = False

    def __init__(self, seconds: float):
        self.seconds = seconds

    def __call__(self, map_img, query_img, map_det=None, query_det=None):
        time.sleep(self.seconds)
        return Alignment.undecided()


def test_offline_aligns_every_frame_and_scores_it():
    route = taught(sift_spec())
    results = replay(route, frames(12, 15.0))
    s = summary(results)
    assert s["frames"] == s["aligned"] == 12 and s["dropped"] == 0
    assert s["scored"] == 12 and s["mean_error_px"] <= 1.0
    assert [r.place for r in results][:2] == ["p0", "p0"] and results[-1].place == "p3"


def test_real_time_drops_the_frames_a_slow_aligner_cannot_keep_up_with():
    route = taught(sift_spec())
    route.aligner, route.taught = Slow(0.1), {k: TaughtMap(route.images[k], None) for k in route.taught}
    results = replay(route, frames(30, 30.0), realtime=True)  # 1 s of frames, 0.1 s each: about 10 aligned
    s = summary(results)
    assert s["frames"] == 30 and 6 <= s["aligned"] <= 12 and s["dropped"] == 30 - s["aligned"]
    assert s["latency_median_s"] >= 0.1  # from arrival to result, the compute at least
    assert results[0].aligned and results[-1].aligned  # the first frame and the last one that came
    offline = summary(replay(route, frames(30, 30.0)))
    assert offline["dropped"] == 0


def test_real_time_at_a_slow_camera_drops_nothing():
    route = taught(sift_spec())
    assert summary(replay(route, frames(6, 0.5), realtime=True))["dropped"] == 0


def test_frames_far_from_their_place_are_flagged_and_good_ones_rarely():
    """The map predicts the support of a good frame from its own neighbour alignments; a frame of another scene
    (the robot lost) gets far less and is flagged."""
    route = taught(sift_spec(), places=6)
    support = self_support(route)
    assert len(support) == 10 and support.min() > 0
    threshold = support_threshold(support, 0.05)
    good = replay(route, frames(10, 5.0, places=6), threshold=threshold)
    lost = [RecordedFrame(f.time, f.distance_m, lambda i=i: view(i, seed=1), math.nan)
            for i, f in enumerate(frames(10, 5.0, places=6))]
    bad = replay(route, lost, threshold=threshold)
    assert sum(r.flagged for r in good) <= 1 and sum(r.flagged for r in bad) >= 9
    assert np.isnan(summary(bad).get("mean_error_px", np.nan))


def slow_route(seconds: float):
    route = taught(sift_spec())
    route.aligner, route.taught = Slow(seconds), {k: TaughtMap(route.images[k], None) for k in route.taught}
    return route


def test_two_frames_in_flight_keep_up_with_twice_the_frames():
    """Two aligners of 0.1 s a frame (sleeping, so both run at once) align about 20 of a second's 30 frames, where
    one aligns about 10; each frame still takes its 0.1 s."""
    one = summary(replay(slow_route(0.1), frames(30, 30.0), realtime=True))
    two_results = replay(slow_route(0.1), frames(30, 30.0), realtime=True, replicas=[slow_route(0.1)])
    two = summary(two_results, aligners=2)
    assert 6 <= one["aligned"] <= 12 and 15 <= two["aligned"] <= 24 and two["frames"] == 30
    assert two["latency_median_s"] >= 0.1 and 14 <= two["frames_per_s"] <= 20.5
    assert two_results[0].aligned and two_results[1].aligned  # both aligners take a frame at once


def test_frames_in_flight_give_each_frame_the_same_alignment():
    alone = replay(taught(sift_spec()), frames(12, 15.0))
    in_flight = replay(taught(sift_spec()), frames(12, 15.0), replicas=[taught(sift_spec())])
    assert [(r.place, r.shift_px, r.votes) for r in in_flight] == [(r.place, r.shift_px, r.votes) for r in alone]
    assert all(r.aligned for r in in_flight)


def test_a_place_threshold_is_the_neighbour_ratio_quantile_times_its_support():
    support = {"a": np.array([10.0, 12.0]), "b": np.array([40.0, 50.0]), "end": np.array([30.0])}
    c = np.quantile([10 / 12, 12 / 10, 40 / 50, 50 / 40], 0.05)
    got = place_thresholds(support, 0.05)
    assert got == pytest.approx({"a": c * 11.0, "b": c * 45.0, "end": c * 30.0})
    assert place_thresholds({"only": np.array([7.0])}, 0.05) == {"only": 7.0}  # no place of two: pooled


def test_per_place_thresholds_keep_false_alarms_near_alpha_and_catch_lost_frames_at_strong_places():
    """A simulation: places differ in how many votes a good frame gets (lognormal strengths), a frame's support is
    its place's strength times noise, and a lost frame (another place's view) gets a few chance votes whatever its
    place. The pooled quantile is set by the weak places and lets most lost frames through; the per-place
    threshold flags a good frame about alpha of the time and most lost frames at the places strong enough to
    tell."""
    rng = np.random.default_rng(0)
    n, alpha = 4000, 0.05
    strength = rng.lognormal(3.0, 0.8, n)
    support = {f"p{i}": strength[i] * rng.lognormal(0, 0.25, 2 if 0 < i < n - 1 else 1) for i in range(n)}
    good = strength * rng.lognormal(0, 0.25, n)
    lost = rng.lognormal(np.log(8.0), 0.3, n)
    per_place = np.array(list(place_thresholds(support, alpha).values()))
    every = support_threshold(pooled(support), alpha)
    false_alarms = {"pooled": np.mean(good < every), "per place": np.mean(good < per_place)}
    power = {"pooled": np.mean(lost < every), "per place": np.mean(lost < per_place)}
    assert false_alarms["per place"] <= 2 * alpha and false_alarms["pooled"] <= 2 * alpha
    assert power["per place"] >= 0.5 and power["per place"] >= power["pooled"] + 0.3, (false_alarms, power)


def test_per_place_thresholds_flag_lost_frames_on_a_planted_path():
    route = taught(sift_spec(), places=6)
    from landmarks.navigation.replay import neighbour_support

    thresholds = place_thresholds(neighbour_support(route), 0.05)
    good = replay(route, frames(10, 5.0, places=6), threshold=thresholds)
    lost = [RecordedFrame(f.time, f.distance_m, lambda i=i: view(i, seed=1), math.nan)
            for i, f in enumerate(frames(10, 5.0, places=6))]
    bad = replay(route, lost, threshold=thresholds)
    assert sum(r.flagged for r in good) <= 1 and sum(r.flagged for r in bad) >= 9
