"""The versus_baseline study: every combination against the strongest baseline and SIFT, per pair condition. Known
answers planted in hand-made alignment tables (errors whose differences are exact), through the library and through
the stage on a hand-made rectified artifact (two training seeds, two conditions)."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from tiny import run_stage_inprocess

from landmarks.evaluate.studies.versus_baseline import (
    VersusSettings,
    versus_baselines,
    versus_figure,
    versus_markdown,
)
from landmarks.types.runs import Runs

N_PLACES = 4
# pair 2p: place p's night-day pair, 2p + 1: its night-night pair; the strongest baseline's error on pair i is i + 1
ALIKED = np.arange(1.0, 2 * N_PLACES + 1)
CONDITIONS = np.array(["night-day", "night-night"] * N_PLACES)
PLACES = np.repeat(np.arange(N_PLACES), 2)
GT = np.linspace(-20.0, 30.0, 2 * N_PLACES)
# errors per combination and seed (the baselines' one run counts for every seed)
PLANTED = {
    "none-aliked": [ALIKED, ALIKED],
    "none-sift": [ALIKED + 2, ALIKED + 2],
    "optflow-template": [ALIKED + 1, ALIKED + 3],  # per-seed means 1 and 3 above ALIKED's: sd sqrt(2)
    "optflow-conv": [np.where(CONDITIONS == "night-day", ALIKED - 0.5, ALIKED)] * 2,  # better by day only
}


def settings(failure_px: float = 7.0) -> VersusSettings:
    return VersusSettings(failure_px=failure_px, reference_width=320.0, cdf_max_px=70.0, alpha=0.05,
                          alternative="two-sided", bootstrap_resamples=200, bootstrap_level=0.95, bootstrap_seed=0,
                          figure_best=2)


def planted_runs() -> Runs:
    est = {n: np.stack([GT + e for e in rows]) for n, rows in PLANTED.items()}
    return Runs(seeds=[0, 1], gt=GT, places=PLACES, estimate=est,
                ok={n: np.ones_like(v, bool) for n, v in est.items()}, conditions=CONDITIONS)


def test_the_planted_differences_come_back():
    runs = planted_runs()
    result = versus_baselines(runs, ["none-aliked", "none-sift"], settings(), width=320.0, dataset="x")
    assert [c.condition for c in result.conditions] == ["all", "night-day", "night-night"]
    every, day, night = result.conditions
    assert (every.n_pairs, every.n_places, day.n_pairs, day.n_places) == (8, 4, 4, 4)
    assert every.scores["none-aliked"].mean_error_px == pytest.approx(4.5)
    assert every.scores["none-aliked"].failure_rate == pytest.approx(1 / 8)  # 8 > 7 px
    assert every.scores["none-sift"].failure_rate == pytest.approx(3 / 8)  # 8, 9, 10
    sift = every.versus["none-aliked"]["none-sift"]
    assert (sift.difference.estimate, sift.difference.low, sift.difference.high) == pytest.approx((2, 2, 2))
    assert sift.ratio == pytest.approx(6.5 / 4.5) and sift.better_in == 0
    template = every.versus["none-aliked"]["optflow-template"]
    assert template.difference.estimate == pytest.approx(2.0) and template.better_in == 0
    assert every.sd_over_seeds["optflow-template"] == pytest.approx(math.sqrt(2))
    assert every.sd_over_seeds["none-aliked"] == 0.0
    # against SIFT: seed 0's mean is 1 px below SIFT's, seed 1's 1 px above
    assert every.versus["none-sift"]["optflow-template"].better_in == 1
    assert every.versus["none-sift"]["none-aliked"].difference.estimate == pytest.approx(-2.0)
    # per condition: better by day, equal to the strongest on every night pair
    conv_day, conv_night = day.versus["none-aliked"]["optflow-conv"], night.versus["none-aliked"]["optflow-conv"]
    assert conv_day.difference.estimate == pytest.approx(-0.5) and conv_day.better_in == 2
    assert conv_night.difference.estimate == 0.0 and conv_night.test.p_adjusted == 1.0
    assert "every place" in conv_night.test.note
    # Holm: every adjusted p at least its raw one, the family being the three other combinations
    for c in result.conditions:
        tests = [v.test for v in c.versus["none-aliked"].values()]
        assert len(tests) == 3 and all(t.p_adjusted >= t.p_value for t in tests)
    assert day.order()[0] == "optflow-conv" and "none-aliked" not in every.versus["none-aliked"]
    # optflow-conv gives the strongest's very estimate on every night pair and on none of the day pairs
    assert conv_night.same_estimate == 1.0 and conv_day.same_estimate == 0.0
    assert every.versus["none-aliked"]["optflow-conv"].same_estimate == 0.5
    assert template.same_estimate == 0.0 and sift.same_estimate == 0.0


def test_markdown_and_figure():
    runs = planted_runs()
    result = versus_baselines(runs, ["none-aliked", "none-sift"], settings(), width=320.0, dataset="x",
                              missing=["optflow-position"])
    md = versus_markdown(result)
    assert [line for line in md.splitlines() if line.startswith("## ")] == [
        "## all: 8 pairs, 4 places", "## night-day: 4 pairs, 4 places", "## night-night: 4 pairs, 4 places"]
    day_row = next(line for line in md.split("## night-day")[1].splitlines() if line.startswith("| optflow-conv "))
    assert "-0.50 [-0.50, -0.50]" in day_row and "2/2" in day_row
    assert "not aligned (left out): optflow-position" in md
    fig = versus_figure(result, runs)
    assert len(fig.axes) == 3
    # the references and the figure_best (2) others per panel
    assert all(len([ln for ln in ax.get_lines() if ln.get_gid() is None]) == 4 for ax in fig.axes)


# --- the stage, on a hand-made rectified artifact -------------------------------------------------------------

def write_results(results, names=tuple(PLANTED), conv_seeds=(0,)):
    """A rectified artifact of the planted pairs and the planted alignment tables (optflow-conv for ``conv_seeds``
    only); returns the dataset's folder."""
    root = results / "synthetic"
    rect = root / "rectified"
    rect.mkdir(parents=True)
    records = [{"image_id": f"p{p:03d}_t{t:03d}", "place": p, "traversal": t, "time": 1.65e9 + 7200 * t + p}
               for t in range(3) for p in range(N_PLACES)]
    pd.DataFrame(records).to_csv(rect / "records.csv", index=False)
    n = 2 * N_PLACES
    pairs = pd.DataFrame({"pair_id": np.arange(n), "map_id": [f"p{p:03d}_t000" for p in PLACES],
                          "query_id": [f"p{p:03d}_t{1 + i % 2:03d}" for i, p in enumerate(PLACES)], "gt_px": GT,
                          "condition": CONDITIONS})
    pairs.to_csv(rect / "pairs.csv", index=False)
    (rect / "folds.json").write_text(json.dumps([{"index": 0, "train_ids": [], "eval_pair_ids": list(range(n))}]))
    (rect / "meta.json").write_text(json.dumps({"dataset": "synthetic", "eval_width": 320, "n_images": len(records),
                                                "n_places": N_PLACES, "n_traversals": 3, "n_eval_pairs": n,
                                                "n_folds": 1, "pyramid_levels": 1}))
    for name in names:
        for seed, e in enumerate(PLANTED[name]):
            if name.startswith("none-") and seed > 0 or name == "optflow-conv" and seed not in conv_seeds:
                continue
            folder = root / "alignment" if name.startswith("none-") else root / "seeds" / str(seed) / "alignment"
            folder.mkdir(parents=True, exist_ok=True)
            pd.DataFrame({"pair_id": np.arange(n), "fold": 0, "map_image": pairs.map_id,
                          "query_image": pairs.query_id, "gt_px": GT, "estimate_px": GT + e, "error_px": e,
                          "ok": True, "votes": 1}).to_csv(folder / f"{name}.csv", index=False)
    return root


WORLD = ["dataset=synthetic", "pipeline.seeds=[0,1]", "score.failure_px=7"]


def test_the_stage_writes_the_planted_answers_the_same_bytes_twice(tmp_path):
    root = write_results(tmp_path / "results")
    run = run_stage_inprocess("versus_baseline", tmp_path / "results", world=WORLD)
    assert "note: optflow-conv is not aligned for every seed" in run.stdout  # seed 0 only
    assert "note: not aligned yet, left out" in run.stdout and "optflow-position" in run.stdout
    out = root / "studies"
    doc = json.loads((out / "versus_baseline.json").read_text())
    assert doc["references"] == ["none-aliked", "none-sift"] and doc["seeds"] == [0, 1]
    assert doc["threshold_px"] == 7.0  # score.failure_px, through conf's interpolation
    every = doc["conditions"][0]
    rows = {r["combination"]: r for r in every["rows"]}
    assert set(rows) == {"none-aliked", "none-sift", "optflow-template"}
    assert rows["none-sift"]["versus"]["none-aliked"]["difference_px"]["estimate"] == pytest.approx(2.0)
    assert rows["optflow-template"]["sd_over_seeds"] == pytest.approx(math.sqrt(2))
    assert rows["optflow-template"]["versus"]["none-sift"]["better_in"] == 1
    assert rows["none-sift"]["failure_rate"] == pytest.approx(3 / 8)
    assert [c["condition"] for c in doc["conditions"]] == ["all", "night-day", "night-night"]
    first = {p: (out / f"versus_baseline.{p}").read_bytes() for p in ("json", "md", "png")}
    run_stage_inprocess("versus_baseline", tmp_path / "results", world=WORLD)
    assert {p: (out / f"versus_baseline.{p}").read_bytes() for p in first} == first


def test_missing_alignments_are_one_line(tmp_path):
    write_results(tmp_path / "none", names=())
    run = run_stage_inprocess("versus_baseline", tmp_path / "none", world=WORLD, check=False)
    assert run.returncode == 2 and "no alignment results for seeds [0, 1]" in run.error
    write_results(tmp_path / "nobase", names=("optflow-template",))
    run = run_stage_inprocess("versus_baseline", tmp_path / "nobase", world=WORLD, check=False)
    assert run.returncode == 2 and "no baseline to compare with (none-aliked, none-sift not aligned)" in run.error
