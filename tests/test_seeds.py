"""Seeds as a sweep dimension: the score and report stages (real command lines) aggregate constructed alignment
files of two training seeds; and the analysis library on the same kind of data."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from conftest import PROJECT_ROOT

from landmarks.data.imageio import encode_png

N_PLACES, PER_PLACE = 20, 3
METHODS, ALIGNERS = ["optflow", "temporal"], ["template", "conv"]


def _estimates(gt: np.ndarray, rng: np.random.Generator) -> dict[str, list[np.ndarray]]:
    """Per combination, one estimate per seed (the baseline: one, it is not trained)."""
    n = gt.size
    sift = gt + rng.normal(0, 4, n)
    sift[rng.random(n) < 0.05] = 150.0
    return {
        "none-sift": [sift],
        "optflow-template": [gt + rng.normal(0, 2, n), gt + rng.normal(0, 3, n)],
        "optflow-conv": [gt + rng.normal(0, 15, n), gt + rng.normal(0, 16, n)],
        "temporal-template": [np.zeros(n), np.zeros(n)],  # undecided everywhere: shift 0, the constant itself
        "temporal-conv": [gt + rng.normal(0, 8, n), gt + rng.normal(0, 10, n)],
    }


def _write_tree(results, rng):
    root = results / "synthetic"
    rect = root / "rectified"
    rect.mkdir(parents=True)
    n = N_PLACES * PER_PLACE
    places = np.repeat(np.arange(N_PLACES), PER_PLACE)
    gt = rng.normal(0, 23, n)
    records = [{"image_id": f"p{p:03d}_t{t:03d}", "place": p, "traversal": t, "time": 1e9 + 7200 * t + p}
               for p in range(N_PLACES) for t in range(PER_PLACE + 1)]
    pd.DataFrame(records).to_csv(rect / "records.csv", index=False)
    (rect / "images").mkdir()
    for r in records:  # the report's failure viewer draws the pairs: small textured working-resolution images
        img = rng.integers(0, 255, (32, 64, 3), dtype=np.uint8)
        (rect / "images" / f"{r['image_id']}.png").write_bytes(encode_png(img))
    pairs = pd.DataFrame({"pair_id": np.arange(n), "map_id": [f"p{p:03d}_t000" for p in places],
                          "query_id": [f"p{p:03d}_t{1 + i % PER_PLACE:03d}" for i, p in enumerate(places)],
                          "gt_px": gt, "condition": np.where(places % 2 == 0, "day", "night")})
    pairs.to_csv(rect / "pairs.csv", index=False)
    (rect / "folds.json").write_text(json.dumps([{"index": 0, "train_ids": [], "eval_pair_ids": list(range(n))}]))
    (rect / "meta.json").write_text(json.dumps({"dataset": "synthetic", "eval_width": 320, "n_images": len(records),
                                                "n_places": N_PLACES, "n_traversals": PER_PLACE + 1,
                                                "n_eval_pairs": n, "n_folds": 1, "pyramid_levels": 1}))
    est = _estimates(gt, rng)
    for name, rows in est.items():
        for seed, a in enumerate(rows):
            frame = pd.DataFrame({"pair_id": np.arange(n), "fold": 0, "map_image": pairs["map_id"],
                                  "query_image": pairs["query_id"], "gt_px": gt, "estimate_px": a,
                                  "error_px": np.abs(a - gt), "ok": name != "temporal-template", "votes": 1})
            # the seconds in their own file, as the align stage writes them (issue 30)
            timing = pd.DataFrame({"pair_id": np.arange(n), "detect_s": 0.1, "match_s": 0.01 * (seed + 1),
                                   "seconds": 0.1 + 0.01 * (seed + 1)})
            if name != "none-sift":
                timing["map_s"] = 0.2
            base = root if name == "none-sift" else root / "seeds" / str(seed)
            for table, folder in ((frame, base / "alignment"), (timing, base / "timing" / "align")):
                folder.mkdir(parents=True, exist_ok=True)
                table.sample(frac=1.0, random_state=seed).to_csv(folder / f"{name}.csv", index=False)  # any order
    return gt, places, est


def _stage(name, results):
    cmd = [sys.executable, "-m", f"stages.{name}", f"pipeline.results={results}", "pipeline.seeds=[0,1]",
           f"pipeline.methods=[{','.join(METHODS)}]", f"pipeline.aligners=[{','.join(ALIGNERS)}]",
           "pipeline.extra_aligners=[]", "pipeline.baselines=[sift]", "pipeline.baseline.aligner=sift",
           "score.permutations=499", "score.bootstrap.resamples=500"]
    proc = subprocess.run(cmd, cwd=PROJECT_ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


def test_score_and_report_aggregate_two_seeds(tmp_path):
    results = tmp_path / "results"
    gt, places, est = _write_tree(results, np.random.default_rng(0))
    _stage("score", results)
    root = results / "synthetic"
    scores = json.loads((root / "scores.json").read_text())
    assert set(scores) == set(est) | {"none-constant"}
    for name, rows in est.items():
        s = scores[name]
        means = [float(np.abs(a - gt).mean()) for a in (rows if len(rows) == 2 else rows * 2)]
        assert s["seeds"]["0"]["mean_error_px"] == pytest.approx(means[0])
        assert s["seeds"]["1"]["mean_error_px"] == pytest.approx(means[1])
        assert s["mean_error_px"] == pytest.approx(np.mean(means))  # seeds pooled = mean over seeds
        assert s["mean_error_sd"] == pytest.approx(np.std(means, ddof=1), abs=1e-9)
        lo, hi = s["mean_error_ci"]
        assert lo <= s["mean_error_px"] <= hi and lo < hi
    assert scores["none-constant"]["mean_error_px"] == pytest.approx(np.abs(gt).mean())
    assert scores["temporal-template"]["undecided_share"] == 1.0 and scores["optflow-conv"]["undecided_share"] == 0
    # fair timing, in timings.json (not scores.json, whose bytes then reproduce): per pair = mean of `seconds` over
    # seeds; per call adds map_s where the files carry it
    timings = json.loads((root / "timings.json").read_text())
    assert not {"per_pair_s", "total_s", "fps"} & set(scores["optflow-template"]) and set(timings) == set(scores)
    assert timings["optflow-template"]["per_pair_s"] == pytest.approx(0.115)
    assert timings["optflow-template"]["per_call_s"] == pytest.approx(0.315)
    assert timings["none-sift"]["per_call_s"] is None and timings["none-sift"]["per_pair_s"] == pytest.approx(0.11)
    cdf = pd.read_csv(root / "cdf.csv")
    assert {"cdf_low", "cdf_high"} <= set(cdf.columns)
    assert (cdf["cdf_low"] <= cdf["cdf"] + 1e-12).all() and (cdf["cdf"] <= cdf["cdf_high"] + 1e-12).all()

    _stage("report", results)
    stats = json.loads((root / "stats.json").read_text())
    assert stats["seeds"] == [0, 1]
    # the undecided combination equals the constant: no information, so never a representative
    assert not stats["informative"]["temporal-template"]["significant"]
    assert stats["representatives"] == ["none-sift", "optflow-template", "temporal-conv"]
    assert stats["meaningful"] == stats["representatives"]
    assert stats["meaningfulness"]["optflow-template"]["n_seeds"] == 2
    v = stats["verdict"]
    assert v["best"] == v["compared"] == "optflow-template" and v["seeds_better"] == 2 and v["seeds_best"] == 2
    assert v["difference"]["high"] < 0 and set(v["by_condition"]) == {"day", "night"}
    assert stats["friedman"]["statistic"] is not None and len(stats["wilcoxon_vs_baseline"]) == 2
    counts = {(r["method"], r["aligner"]): r["representative in seeds"] for r in stats["representative_counts"]}
    assert counts[("optflow", "template")] == 2
    report = (root / "report.md").read_text()
    first = next(line for line in report.splitlines() if line.startswith("Verdict:"))
    assert "optflow-template" in first and "holds across seeds" in first and "On night pairs" in first
    assert "Seeds: 2 trainings" in report and "no-information reference" in report and "study: p" in report
    assert (root / "report.html").is_file() and "[timing.md](timing.md)" in report and "## Table 3" not in report
    timing_md = (root / "timing.md").read_text()
    assert "## Table 3" in timing_md and "computed once at teach time" in timing_md and "optflow-template" in timing_md
    # the per-condition section: a table row per condition, a CDF grid per condition, the error by query hour
    assert "## By condition" in report and "figures/cdf_grid_night.png" in report
    assert (root / "figures" / "cdf_grid_day.png").is_file() and (root / "figures" / "error_by_hour.png").is_file()

    # the cross-dataset summary is a stage of its own (DVC knows its inputs); the report no longer writes it
    assert not (results / "summary.md").exists()
    _stage("summary", results)
    summary = (results / "summary.md").read_text()
    assert summary.startswith("# Cross-dataset summary") and "synthetic" in summary
    assert all(name in summary for name in est)


def test_analysis_with_one_seed_says_the_seeds_are_not_measured():
    from landmarks.evaluate.analysis import analyse
    from landmarks.evaluate.tables import statistics_markdown, verdict_markdown
    from landmarks.types.runs import Runs

    rng = np.random.default_rng(1)
    n = N_PLACES * PER_PLACE
    gt = rng.normal(0, 23, n)
    est = {k: np.asarray(v[:1]) for k, v in _estimates(gt, rng).items()}
    runs = Runs([0], gt, np.repeat(np.arange(N_PLACES), PER_PLACE), est,
                {k: np.ones_like(v, dtype=bool) for k, v in est.items()}).with_constant("none-constant", 0.0)
    a = analyse(runs, study=list(est), baseline="none-sift", reference="none-constant", threshold_px=70.0, width=320,
                reference_width=320, tie_tolerance=0.0, alpha=0.05, n_permutations=199, n_resamples=300, level=0.95,
                seed=0)
    assert "One training seed only" in verdict_markdown(a)
    assert a.reference_meaningfulness.note.startswith("constant estimate")
    # with two meaningful representatives the Friedman test is not run, and the report says so
    two = analyse(runs, study=["none-sift", "optflow-template"], baseline="none-sift", reference="none-constant",
                  threshold_px=70.0, width=320, reference_width=320, tie_tolerance=0.0, alpha=0.05,
                  n_permutations=199, n_resamples=300, level=0.95, seed=0)
    assert "at least 3" in two.friedman.note
    from landmarks.evaluate.errors import score

    scores = {k: score(runs.estimate[k][0], gt, combination=k, threshold_px=70.0) for k in runs.estimate}
    md = "\n".join(statistics_markdown(two, scores))
    assert "needs at least 3" in md and "Seeds:" not in md


def test_the_verdict_compares_a_landmark_combination_never_another_baseline():
    """With several baselines (issue 31) the strongest is the one compared with; the other baselines are not landmark
    combinations. When only baselines pass the meaningfulness test the verdict says so; when a landmark combination
    passes, it is the one compared, even where another baseline has a lower error."""
    from landmarks.evaluate.analysis import analyse
    from landmarks.evaluate.tables import verdict_markdown
    from landmarks.types.runs import Runs

    rng = np.random.default_rng(3)
    n = N_PLACES * PER_PLACE
    gt = rng.normal(0, 23, n)
    base = {"none-aliked": gt + rng.normal(0, 2, n), "none-sift": gt + rng.normal(0, 3, n)}

    def verdict(extra):
        est = {k: np.asarray([v]) for k, v in {**base, **extra}.items()}
        runs = Runs([0], gt, np.repeat(np.arange(N_PLACES), PER_PLACE), est,
                    {k: np.ones_like(v, dtype=bool) for k, v in est.items()}).with_constant("none-constant", 0.0)
        return analyse(runs, study=list(est), baseline="none-aliked", reference="none-constant", threshold_px=70.0,
                       width=320, reference_width=320, tie_tolerance=0.0, alpha=0.05, n_permutations=199,
                       n_resamples=300, level=0.95, seed=0)

    only_baselines = verdict({"optflow-template": np.zeros(n)})  # no information: never meaningful
    assert only_baselines.verdict.compared is None
    assert "no landmark combination passed" in verdict_markdown(only_baselines)
    with_landmark = verdict({"optflow-template": gt + rng.normal(0, 8, n)})
    assert with_landmark.verdict.best == "none-aliked" and with_landmark.verdict.compared == "optflow-template"
    assert "the best landmark combination is optflow-template" in verdict_markdown(with_landmark)
