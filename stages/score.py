"""Stage `score`: errors, CDFs, failure rates, intervals and timings of every combination aligned on a dataset.

Reads the alignment CSVs of every seed of ``pipeline.seeds`` (``<results>/<dataset>/seeds/<seed>/alignment/*.csv``,
the baseline's ``<results>/<dataset>/alignment/``) and scores each combination and the no-information reference
(``score.reference``: a constant estimate) with the seeds' pairs pooled. Writes ``scores.json`` (keyed by
``<method>-<aligner>``; DVC metrics: the scores, bootstrap intervals over places, per-seed numbers and timings) and
``cdf.csv`` (long format: combination, error_px, cdf, cdf_low, cdf_high; a DVC plot).
"""

from __future__ import annotations

import pandas as pd
from omegaconf import DictConfig

from landmarks.artifacts import Layout
from landmarks.artifacts.alignments import load_runs
from landmarks.artifacts.atomic import write_csv_atomic, write_json_atomic
from landmarks.artifacts.rectified import Rectified
from landmarks.evaluate.analysis import Runs, cdf_bands, score_runs
from landmarks.evaluate.errors import cdf_grid, unscored
from stages.cli import StageError, layout_of, scored_combinations, stage_main

CDF_CSV = "cdf.csv"


def run(cfg: DictConfig) -> None:
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified)
    width = float(rect.meta["eval_width"])
    s = cfg.score
    if rect.meta.get("has_ground_truth", True) and not rect.eval_pairs:
        raise StageError(f"{layout.rectified}: ground truth was given but no pair is evaluated; nothing to score "
                         f"(check dataset.split and the map traversal, then re-run rectify)")
    runs = load_runs(layout, rect, scored_combinations(cfg), cfg.pipeline.seeds)
    if not rect.meta.get("has_ground_truth", True):
        return write_unscored(layout, runs, rect.meta["dataset"], threshold_px=s.failure_px, width=width,
                              reference_width=s.reference_width, rectified=rect.identity)
    runs = runs.with_constant(s.reference.name, s.reference.shift_px)
    boot = dict(n_resamples=s.bootstrap.resamples, seed=s.bootstrap.seed, level=s.bootstrap.level)
    scores = score_runs(runs, threshold_px=s.failure_px, width=width, reference_width=s.reference_width, **boot)
    for d in scores.values():
        d["mean_error_fraction"] = None if d["mean_error_px"] is None else d["mean_error_px"] / width
        d["median_error_fraction"] = None if d["median_error_px"] is None else d["median_error_px"] / width
        d["rectified"] = rect.identity  # what these scores were computed from (its ground truth included)
    grid = cdf_grid(s.cdf_max_px, s.cdf_step_px, width=width, reference_width=s.reference_width)
    cdf = cdf_bands(runs, grid, **boot)
    for name, d in scores.items():
        lo, hi = d["mean_error_ci"]
        per_pair = d["per_pair_s"] if d["per_pair_s"] is not None else d["total_s"]
        print(f"{name:28s} mean {d['mean_error_px']:7.2f} px [{lo:.2f}, {hi:.2f}]  median {d['median_error_px']:6.2f} px  "
              f"failures {100 * d['failure_rate']:5.1f} %  {1e3 * (per_pair or 0.0):7.1f} ms/pair")
    rect.check_unchanged()
    write_json_atomic(layout.scores, scores)
    write_csv_atomic(layout.root / CDF_CSV, cdf)


def write_unscored(layout: Layout, runs: Runs, dataset: str, rectified: str | None = None, **scaling) -> None:
    """A recording without ground truth: its pairs were aligned, not scored; counts and timings only."""
    scores = {}
    for name, est in runs.estimate.items():
        cols = runs.seconds.get(name, {})
        s = unscored(est.ravel(), combination=name, ok=runs.ok[name].ravel(), detection_s=cols.get("detect_s"),
                     matching_s=cols.get("match_s"), **scaling)
        scores[name] = {**s.to_dict(), "ground_truth": False, "mean_error_fraction": None,
                        "median_error_fraction": None, "rectified": rectified}
        print(f"{name:28s} {s.n_pairs} pairs aligned ({s.n_undecided} undecided), not scored  "
              f"{1e3 * s.total_s:7.1f} ms/pair")
    print(f"no ground truth was given for {dataset}: the pairs were aligned, not scored")
    write_json_atomic(layout.scores, scores)
    write_csv_atomic(layout.root / CDF_CSV, pd.DataFrame(columns=["combination", "error_px", "cdf"]))


main = stage_main(run)

if __name__ == "__main__":
    main()
