"""The align stage's pair loop: one row per evaluation pair, the map side taught once per map image."""

from __future__ import annotations

import numpy as np

from landmarks.align.base import Alignment, TaughtMap
from landmarks.align.pairs import COLUMNS, align_pairs, alignment_line
from landmarks.data.records import Pair


class FakeRectified:
    identity = "abc"

    def __init__(self):
        # two pairs share map image m0: it must be taught once
        self.eval_pairs = [Pair(0, "m0", "q0", 5.0), Pair(1, "m0", "q1", -3.0), Pair(2, "m1", "q2", 1.0)]

    def fold_of_pair(self):
        return {0: 0, 1: 0, 2: 1}

    def eval_image(self, image_id):
        return np.full((8, 16, 3), int(image_id[1:]), np.uint8)


class CountingAligner:
    uses_detections = False

    def __init__(self):
        self.taught = []

    def teach(self, map_img, map_det):
        self.taught.append(int(map_img[0, 0, 0]))
        return TaughtMap(map_img, map_det)

    def repeat(self, taught, query_img, query_det):
        return Alignment(float(query_img[0, 0, 0]), 3, True)


def test_one_row_per_pair_and_one_teach_per_map_image():
    aligner = CountingAligner()
    frame = align_pairs(FakeRectified(), aligner)
    assert list(frame.columns) == COLUMNS
    assert frame["pair_id"].tolist() == [0, 1, 2] and frame["fold"].tolist() == [0, 0, 1]
    assert aligner.taught == [0, 1]  # m0 once, m1 once
    np.testing.assert_allclose(frame["estimate_px"], [0.0, 1.0, 2.0])
    np.testing.assert_allclose(frame["error_px"], [5.0, 4.0, 1.0])
    assert (frame["rectified"] == "abc").all() and frame["ok"].all()
    assert (frame["seconds"] == frame["detect_s"] + frame["match_s"]).all()
    line = alignment_line("none-fake", frame, "out.csv")
    assert line.startswith("none-fake: mean error 3.33 px, median 4.00 px over 3 pairs (0 undecided)")


def test_detections_are_looked_up_in_the_pairs_fold():
    seen = []

    class Recorder(CountingAligner):
        def repeat(self, taught, query_img, query_det):
            seen.append((taught.detections, query_det))
            return Alignment.undecided()

    detections = {0: {"m0": ("d-m0", 0.5), "q0": ("d-q0", 0.25), "q1": ("d-q1", 0.125)},
                  1: {"m1": ("d-m1", 0.5), "q2": ("d-q2", 1.0)}}
    frame = align_pairs(FakeRectified(), Recorder(), detections)
    assert seen == [("d-m0", "d-q0"), ("d-m0", "d-q1"), ("d-m1", "d-q2")]
    assert frame["detect_s"].tolist() == [0.25, 0.125, 1.0]  # the query's inference time counts per pair
    assert not frame["ok"].any()
