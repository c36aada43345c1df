"""The score stage in one call: every combination of one dataset scored over every training seed.

:func:`score_dataset` gives ``scores.json`` (keyed by ``<method>-<aligner>``: the scores, bootstrap intervals over
places, per-seed numbers and timings, the identity of the rectified artifact they were computed from) and the CDF
grid with its bootstrap bands (``cdf.csv``, long format), plus the lines the stage prints. A dataset without ground
truth gets counts and timings only (:func:`unscored_dataset`).
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from landmarks.evaluate.analysis import cdf_bands, score_runs
from landmarks.evaluate.errors import unscored
from landmarks.evaluate.settings import ScoreSettings
from landmarks.types.runs import Runs


@dataclass(frozen=True)
class DatasetScores:
    """``scores`` is ``scores.json``, ``cdf`` is ``cdf.csv``, ``lines`` the stage's printout."""

    scores: dict[str, dict]
    cdf: pd.DataFrame
    lines: list[str]


def score_dataset(runs: Runs, settings: ScoreSettings, *, width: float, rectified: str | None) -> DatasetScores:
    """Every combination of ``runs`` and the no-information reference (a constant estimate) scored, the seeds'
    pairs pooled; ``rectified`` (the rectified artifact's identity) is recorded in every entry."""
    runs = runs.with_constant(settings.reference_name, settings.reference_shift_px)
    scores = score_runs(runs, **settings.scaling(width), **settings.bootstrap)
    for d in scores.values():
        d["mean_error_fraction"] = None if d["mean_error_px"] is None else d["mean_error_px"] / width
        d["median_error_fraction"] = None if d["median_error_px"] is None else d["median_error_px"] / width
        d["rectified"] = rectified  # what these scores were computed from (its ground truth included)
    cdf = cdf_bands(runs, settings.cdf_grid(width), **settings.bootstrap)
    lines = []
    for name, d in scores.items():
        lo, hi = d["mean_error_ci"]
        per_pair = d["per_pair_s"] if d["per_pair_s"] is not None else d["total_s"]
        lines.append(f"{name:28s} mean {d['mean_error_px']:7.2f} px [{lo:.2f}, {hi:.2f}]  median "
                     f"{d['median_error_px']:6.2f} px  failures {100 * d['failure_rate']:5.1f} %  "
                     f"{1e3 * (per_pair or 0.0):7.1f} ms/pair")
    return DatasetScores(scores, cdf, lines)


def unscored_dataset(runs: Runs, settings: ScoreSettings, *, width: float, rectified: str | None,
                     dataset: str) -> DatasetScores:
    """A recording without ground truth: its pairs were aligned, not scored; counts and timings only, and an empty
    CDF table."""
    scores, lines = {}, []
    for name, est in runs.estimate.items():
        cols = runs.seconds.get(name, {})
        s = unscored(est.ravel(), combination=name, ok=runs.ok[name].ravel(), detection_s=cols.get("detect_s"),
                     matching_s=cols.get("match_s"), **settings.scaling(width))
        scores[name] = {**s.to_dict(), "ground_truth": False, "mean_error_fraction": None,
                        "median_error_fraction": None, "rectified": rectified}
        lines.append(f"{name:28s} {s.n_pairs} pairs aligned ({s.n_undecided} undecided), not scored  "
                     f"{1e3 * s.total_s:7.1f} ms/pair")
    lines.append(f"no ground truth was given for {dataset}: the pairs were aligned, not scored")
    return DatasetScores(scores, pd.DataFrame(columns=["combination", "error_px", "cdf"]), lines)
