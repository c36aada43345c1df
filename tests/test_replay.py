"""A recorded repeat replayed against a route map (issue 35): offline every frame is aligned; in real time a slow
aligner drops the frames it cannot keep up with, and says how many; scored with ground truth; flagged without."""

from __future__ import annotations

import math
import time

import numpy as np
from test_route_map import sift_spec, taught, view

from landmarks.align.base import Alignment, TaughtMap
from landmarks.navigation.replay import RecordedFrame, replay, self_support, summary, support_threshold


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
