"""The baseline_by_hour study: the baseline aligners against the map for every query traversal, per hour and light
condition, then same against cross condition. Known answers planted through stand-in aligners and images (the
library), and the stage on the tiny world: its SIFT errors are the align stage's on the same pairs."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from tiny import TINY, run_stage_inprocess, stage_config

from landmarks.align.base import Alignment
from landmarks.data.records import ImageRecord, Pair
from landmarks.evaluate.studies.baseline_by_hour import (
    align_by_place,
    by_hour,
    by_hour_markdown,
    places_every,
)

T0 = 1651291200.0  # 04:00 UTC, the synthetic world's map hour
N_PLACES = 3
# traversal -> (hours after the map, condition); traversal 0 is the map
SCHEDULE = {0: (0, "night"), 1: (2, "day"), 2: (4, "day"), 3: (16, "night")}
OFFSET = {1: 10.0, 2: 80.0, 3: 1.0}  # the stand-in aligner's error on each query traversal, px


class Images:
    """Each image is its id, as a 0-d array: what the stand-in aligner reads."""

    def eval_image(self, image_id: str) -> np.ndarray:
        return np.array(image_id)


class Planted:
    """A stand-in aligner without detections: the pair's ground truth plus ``scale`` times its query traversal's
    planted error."""

    uses_detections = False

    def __init__(self, gt: dict, scale: float):
        self.gt, self.scale = gt, scale

    def __call__(self, map_img, query_img, map_det, query_det) -> Alignment:
        key = (str(map_img), str(query_img))
        traversal = int(str(query_img).split("_t")[1])
        return Alignment(self.gt[key] + self.scale * OFFSET[traversal], 1, True)


def world():
    records = [ImageRecord(f"p{p}_t{t}", p, t, T0 + 3600 * h + p) for t, (h, _) in SCHEDULE.items()
               for p in range(N_PLACES)]
    conditions = {r.image_id: SCHEDULE[r.traversal][1] for r in records}
    pairs = [Pair(k, f"p{p}_t0", f"p{p}_t{t}", 5.0 * p - t) for k, (t, p) in
             enumerate((t, p) for t in (1, 2, 3) for p in range(N_PLACES))]
    return records, conditions, pairs


def test_the_planted_errors_per_traversal_and_condition():
    records, conditions, pairs = world()
    place_of = {r.image_id: r.place for r in records}
    gt = {(p.map_id, p.query_id): p.gt_px for p in pairs}
    aligners = {"none-a": Planted(gt, 1.0), "none-b": Planted(gt, -0.5)}
    errors = align_by_place(Images(), pairs, place_of, aligners, n_jobs=1)
    assert errors.errors("none-a").tolist() == [OFFSET[t] for t in (1, 2, 3) for _ in range(N_PLACES)]
    result = by_hour(errors, pairs, records, conditions, threshold_px=70.0, failure_px=70.0, reference_width=320.0,
                     width=320.0, dataset="x")
    assert [(t.traversal, t.hour, t.condition) for t in result.traversals] == [(1, 6.0, "day"), (2, 8.0, "day"),
                                                                               (3, 20.0, "night")]
    assert [(t.traversal, t.hour, t.condition) for t in result.map_traversals] == [(0, 4.0, "night")]
    row = {t.traversal: t.summaries for t in result.traversals}
    assert row[1]["none-a"].mean_error_px == 10.0 and row[1]["none-b"].median_error_px == 5.0
    assert row[2]["none-a"].failure_rate == 1.0 and row[2]["none-b"].failure_rate == 0.0  # 80 and 40 px
    groups = {g.label: g.summaries for g in result.groups}
    assert list(groups) == ["all", "same condition", "cross condition", "query day", "query night"]
    assert groups["same condition"]["none-a"].mean_error_px == 1.0  # the night queries
    assert groups["cross condition"]["none-a"].mean_error_px == pytest.approx(45.0)
    assert groups["cross condition"]["none-a"].failure_rate == pytest.approx(0.5)
    assert groups["all"]["none-a"].n_pairs == 9 and result.n_places == N_PLACES
    md = by_hour_markdown(result)
    assert "map traversal 0 (04.00 h, night)" in md and "| cross condition" in md
    doc = result.to_dict()
    assert doc["traversals"][1]["combinations"]["none-a"]["failure_rate"] == 1.0
    json.dumps(doc)  # JSON-ready
    # every k-th place only
    assert {place_of[p.map_id] for p in places_every(pairs, place_of, 2)} == {0, 2}


def test_the_stage_on_the_tiny_world_is_the_align_stages_sift(tiny, tmp_path):
    from landmarks.align.pairs import align_pairs
    from landmarks.artifacts.rectified import Rectified
    from stages.cli import build_component

    results = tmp_path / "results"
    shutil.copytree(tiny, results)
    run = run_stage_inprocess("baseline_by_hour", results)
    assert "baseline_by_hour -> " in run.stdout and "all: none-sift" in run.stdout
    out = results / "synthetic" / "studies"
    doc = json.loads((out / "baseline_by_hour.json").read_text())
    rect = Rectified.open(results / "synthetic" / "rectified")
    assert doc["combinations"] == ["none-sift", "none-sift_study"]
    assert doc["n_pairs"] == len(rect.pairs) and len(doc["traversals"]) == len({r.traversal for r in rect.records}) - 1
    # the evaluation traversal's row: the align stage's errors of the same aligner on the same pairs
    with stage_config([*TINY, "+aligner=sift"]) as cfg:
        frame = align_pairs(rect, build_component(cfg.aligner.impl))
    eval_traversal = {rect.record_by_id[p.query_id].traversal for p in rect.eval_pairs}
    assert len(eval_traversal) == 1
    (row,) = [t for t in doc["traversals"] if t["traversal"] in eval_traversal]
    assert row["combinations"]["none-sift"]["mean_error_px"] == pytest.approx(frame["error_px"].mean())
    assert row["combinations"]["none-sift"]["n_pairs"] == len(frame)
    first = {p: (out / f"baseline_by_hour.{p}").read_bytes() for p in ("json", "md")}
    run_stage_inprocess("baseline_by_hour", results)
    assert {p: (out / f"baseline_by_hour.{p}").read_bytes() for p in first} == first
