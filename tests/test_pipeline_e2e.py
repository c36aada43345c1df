"""The whole pipeline, every stage, on a tiny synthetic world (conftest's ``tiny_run``: in-process, two mask methods):
every aligner for both methods plus the baseline (and fused) aligned, scored and reported; a re-run is identical;
the robot drives with the trained detectors; the notebook reproduces the report. Slow (a minute or two); CI runs it.
The stages' command lines are driven by test_faults (`dvc repro`), test_launchers (multirun) and test_bad_inputs."""

from __future__ import annotations

import json
import os
import shutil

import pandas as pd
import pytest
from conftest import PROJECT_ROOT
from tiny import TINY_METHODS, TINY_RUN, run_stage_inprocess


def stage(name, results, *extra):
    return run_stage_inprocess(name, results, *extra, world=TINY_RUN)


@pytest.mark.slow
def test_every_combination_end_to_end(tiny_run, tmp_path):
    results = tmp_path / "results"
    shutil.copytree(tiny_run, results)  # re-runs and navigation below write into it
    root = results / "synthetic"
    scores = json.loads((root / "scores.json").read_text())
    methods = TINY_METHODS
    aligners = ["template", "conv", "conv_colour", "sift_masked", "position", "mean_colour", "colour_hist"]
    expected = {"none-sift"} | {f"{m}-{a}" for m in methods for a in aligners}
    assert expected <= set(scores) and len(expected) == 1 + 7 * len(methods) and len(methods) == 2
    assert {f"{m}-fused" for m in methods} <= set(scores)
    pairs = pd.read_csv(root / "rectified" / "pairs.csv")
    # capture times survive the CSV exactly (a 6-digit float format once rounded them to ~3 hours)
    records = pd.read_csv(root / "rectified" / "records.csv")
    place0 = records[records["place"] == 0].sort_values("traversal")["time"].to_numpy()
    assert (place0[1:] - place0[:-1] == 7200.0).all()
    # condition labels: the 04:00 map is night, the tiny world's held-out traversal (12:00) day
    assert set(pairs["map_condition"]) == {"night"} and set(records["condition"]) >= {"day", "night"}
    assert (pairs["condition"] == pairs["map_condition"] + "-" + pairs["query_condition"]).all()
    assert (pairs["cross"] == (pairs["map_condition"] != pairs["query_condition"])).all()
    n_eval = json.loads((root / "rectified" / "meta.json").read_text())["n_eval_pairs"]
    seed0 = root / "seeds" / "0"  # the default training seed's artifacts; the baseline's alignment is seed-free
    for name in expected:
        frame = pd.read_csv((root if name == "none-sift" else seed0) / "alignment" / f"{name}.csv")
        assert len(frame) == n_eval == 6
        assert set(frame["pair_id"]) <= set(pairs["pair_id"])
        assert (frame["error_px"] - (frame["estimate_px"] - frame["gt_px"]).abs()).abs().max() < 1e-6
    # the baseline actually aligns the tiny world: most pairs within the failure threshold
    assert scores["none-sift"]["failure_rate"] <= 0.5
    report = (root / "report.md").read_text()
    assert "Table 1" in report and "none-sift" in report and (root / "report.html").is_file()
    collected = json.loads((root / "method_metrics.json").read_text())
    assert set(collected["masks"]) == set(collected["detector"]) == set(methods)
    assert all(0 <= collected["masks"][m]["precision"] <= 1 for m in methods)
    for method in methods:
        assert (root / "masks" / method / "fold0.json").is_file() and (seed0 / "models" / method / "fold0.pt").is_file()
    # a second run with the same inputs gives byte-identical masks, mask metrics and alignments: their seconds are
    # in timing files of their own (issue 30), which do change
    reproduced = [root / "masks" / "optflow" / "fold0.json", root / "masks" / "optflow" / "metrics.json",
                  seed0 / "alignment" / "optflow-template.csv"]
    timing = [root / "timing" / "generate_masks" / "optflow.json", seed0 / "timing" / "align" / "optflow-template.csv"]
    before = [p.read_bytes() for p in reproduced + timing]
    assert "seconds" not in pd.read_csv(reproduced[-1]).columns and "seconds" in pd.read_csv(timing[-1]).columns
    stage("generate_masks", results, "+method=optflow")
    stage("align", results, "+method=optflow", "+aligner=template")
    assert [p.read_bytes() for p in reproduced] == before[: len(reproduced)]
    assert [p.read_bytes() for p in timing] != before[len(reproduced):]

    # the robot drives the tiny loop with the representatives' trained detectors (issue 7's real detectors)
    # Six pairs carry too little evidence for the calibrated tests to pass a landmark combination as informative,
    # so one trained combination is named besides the representatives: the detector path is always driven.
    drive = ("navigate.conditions=[{name:afternoon,time:'2022-04-30T14:00:00Z',laps:1}]",
             "navigate.combinations=[perfect,none,none-sift,representatives,best-fused,optflow-template]")
    stage("code", results)
    stage("plan_navigation", results, *drive)
    stage("navigate", results, *drive)
    nav = json.loads((root / "navigation" / "summary.json").read_text())
    driven = {r["combination"] for r in nav["runs"]}
    stats_now = json.loads((root / "stats.json").read_text())
    reps = set(stats_now["representatives"])
    assert {"perfect", "none", "none-sift", "optflow-template"} | reps <= driven
    assert (root / "navigation" / "trajectories.png").is_file()
    nav_report = (root / "navigation" / "report.md").read_text()
    assert all(name in nav_report for name in reps | {"optflow-template"}) and "navigation/report.md" in report

    # the notebook reproduces the report's statistics from the same files (executed so that it cannot rot)
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(PROJECT_ROOT / "notebooks" / "results.ipynb", as_version=4)
    os.environ["LANDMARKS_RESULTS"], os.environ["LANDMARKS_DATASET"] = str(results), "synthetic"
    try:
        NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(PROJECT_ROOT / "notebooks")}}).execute()
    finally:
        os.environ.pop("LANDMARKS_RESULTS"), os.environ.pop("LANDMARKS_DATASET")
    stats = json.loads((root / "stats.json").read_text())
    printed = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert f"representatives: {stats['representatives']}" in printed
