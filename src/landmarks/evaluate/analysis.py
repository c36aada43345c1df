"""The score and report stages' statistics in one call each: every combination over every training seed.

:func:`score_runs` gives each combination's scores (pairs of every seed pooled), its bootstrap intervals, its
per-seed numbers and its timings (``scores.json``). :func:`analyse` runs the report's procedure:

1. A constant estimate (the no-information reference, shift 0: what an undecided aligner returns) is scored like a
   combination. Each combination is tested against it (one-sided Wilcoxon on per-place mean errors, Holm over all
   combinations): one that is not shown better carries no information.
2. Representatives (:func:`~landmarks.evaluate.stats.rank_aligners`) are picked among the combinations that carry
   information, on the seed-averaged ``F(T)`` and area under ``F`` (the seeds' errors pooled), plus the baseline.
   How often each aligner is its method's representative in each seed alone is counted too.
3. Table 1: the study's test (OLS on pairs within the failure threshold, two-sided F, Šidák; on the first seed, as
   the study had one training) beside the calibrated one (:func:`~landmarks.evaluate.inference.rank_meaningfulness_test`
   at the Šidák level, ``n`` = the representatives tested). "Meaningful" is the calibrated test's verdict.
4. Differences among the meaningful representatives: the study's Kruskal-Wallis (on the pairs of the first seed, on
   the representatives that pass the study's test), the Friedman test on per-place mean errors, and a two-sided
   Wilcoxon test of each against the baseline (Holm).
5. Intervals: percentile bootstrap over places for mean error and failure rate, and for the verdict's difference.
6. The verdict (:class:`Verdict`).

Places are the units of every paired test and interval: a pair's place is its map image's place.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from landmarks.evaluate.errors import _json_float, failure_rate, scale_px, score, split_combination
from landmarks.evaluate.inference import (
    FriedmanTest,
    Interval,
    PairedTest,
    RankMeaningfulness,
    bootstrap_cdf_band,
    bootstrap_mean,
    friedman_test,
    place_bootstrap_weights,
    place_codes,
    place_means,
    rank_meaningfulness_test,
    rank_meaningfulness_tests,
    wilcoxon_tests,
)
from landmarks.evaluate.stats import (
    DifferenceTest,
    Meaningfulness,
    difference_test,
    meaningfulness_tests,
    rank_aligners,
    sidak_level,
)
from landmarks.types.runs import Runs


def _sd(x) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.std(x, ddof=1)) if x.size > 1 else math.nan


# --------------------------------------------------------------------------------------------------------------
# score


def score_runs(runs: Runs, *, threshold_px: float, width: float, reference_width: float, n_resamples: int,
               seed: int, level: float) -> dict[str, dict]:
    """Every combination's scores as JSON-ready dicts (``scores.json``).

    Each entry is :meth:`Scores.to_dict` of the pairs of every seed pooled (so ``mean_error_px`` and
    ``failure_rate`` are the means over seeds) with, added:

    - ``mean_error_ci``, ``failure_rate_ci``: ``[low, high]``, the ``level`` percentile bootstrap interval over
      places (pairs of a place, and its seeds, resampled together);
    - ``undecided_share``: the share of pairs the aligner left undecided;
    - ``seeds``: ``{seed: {mean_error_px, failure_rate}}`` and ``mean_error_sd``, ``failure_rate_sd``: the
      standard deviation over seeds (None with one seed);
    - ``per_pair_s``: mean of the ``seconds`` column (the query side: map sides are computed once at teach time),
      ``map_s`` and ``per_call_s`` (``seconds + map_s``, when the files carry ``map_s``; else None).
    """
    kw = dict(threshold_px=threshold_px, width=width, reference_width=reference_width)
    t = scale_px(threshold_px, width, reference_width)
    codes, labels = place_codes(runs.places, runs.gt.size)
    weights = place_bootstrap_weights(labels.size, n_resamples=n_resamples, seed=seed)
    out = {}
    for name, est in runs.estimate.items():
        s_count = est.shape[0]
        gt = np.tile(runs.gt, s_count)
        cols = runs.seconds.get(name, {})
        timing = {k: cols[k].ravel() for k in ("detect_s", "match_s") if k in cols}
        sc = score(est.ravel(), gt, combination=name, ok=runs.ok[name].ravel(),
                   detection_s=timing.get("detect_s"), matching_s=timing.get("match_s"), **kw)
        d = sc.to_dict()
        e = runs.errors(name)
        mean_ci = bootstrap_mean(e, runs.places, weights, level=level)
        fail_ci = bootstrap_mean((e > t).astype(float), runs.places, weights, level=level)
        per_seed = {str(sd): {"mean_error_px": float(e[i].mean()), "failure_rate": failure_rate(e[i], **kw)}
                    for i, sd in enumerate(runs.seeds)}
        d.update(
            mean_error_ci=[_json_float(mean_ci.low), _json_float(mean_ci.high)],
            failure_rate_ci=[_json_float(fail_ci.low), _json_float(fail_ci.high)],
            undecided_share=float(np.mean(~runs.ok[name].astype(bool))),
            seeds=per_seed,
            mean_error_sd=_json_float(_sd([v["mean_error_px"] for v in per_seed.values()])),
            failure_rate_sd=_json_float(_sd([v["failure_rate"] for v in per_seed.values()])),
            per_pair_s=_json_float(float(cols["seconds"].mean())) if "seconds" in cols else None,
            map_s=_json_float(float(cols["map_s"].mean())) if "map_s" in cols else None,
            per_call_s=(_json_float(float((cols["seconds"] + cols["map_s"]).mean()))
                        if {"seconds", "map_s"} <= set(cols) else None),
        )
        out[name] = d
    return out


def cdf_bands(runs: Runs, t: np.ndarray, *, n_resamples: int, seed: int, level: float) -> pd.DataFrame:
    """Long frame ``combination, error_px, cdf, cdf_low, cdf_high``: each CDF on ``t`` with its pointwise
    bootstrap band over places (the seeds' pairs pooled)."""
    _, labels = place_codes(runs.places, runs.gt.size)
    weights = place_bootstrap_weights(labels.size, n_resamples=n_resamples, seed=seed)
    frames = []
    for name in runs.estimate:
        f, lo, hi = bootstrap_cdf_band(runs.errors(name), runs.places, t, weights, level=level)
        frames.append(pd.DataFrame({"combination": name, "error_px": t, "cdf": f, "cdf_low": lo, "cdf_high": hi}))
    return pd.concat(frames, ignore_index=True)


# --------------------------------------------------------------------------------------------------------------
# report


@dataclass(frozen=True)
class Verdict:
    """The report's first paragraph, as data.

    ``best`` is the meaningful representative with the lowest mean error (seeds pooled); ``compared`` the
    combination set against the baseline (``best``, or the best landmark combination when the baseline is best).
    ``difference`` is ``compared - baseline`` mean error with its bootstrap interval, ``p_value`` the Holm-adjusted
    Wilcoxon p-value on places; ``seeds_better`` / ``seeds_best`` count the seeds in which ``compared`` has a lower
    mean error than the baseline / is the best meaningful representative. ``by_condition`` holds the same for each
    per-pair condition label (uncorrected p-values), when the pairs carry one.
    """

    best: str | None
    compared: str | None
    baseline: str
    difference: Interval | None
    p_value: float
    n_seeds: int
    seeds_better: int
    seeds_best: int
    by_condition: dict = field(default_factory=dict)
    note: str = ""

    def to_dict(self) -> dict:
        return {
            "best": self.best, "compared": self.compared, "baseline": self.baseline,
            "difference": None if self.difference is None else self.difference.to_dict(),
            "p_value": _json_float(self.p_value), "n_seeds": self.n_seeds, "seeds_better": self.seeds_better,
            "seeds_best": self.seeds_best, "by_condition": self.by_condition, "note": self.note,
        }


@dataclass(frozen=True)
class Analysis:
    """Everything the report prints; see the module docstring for the procedure."""

    seeds: list[int]
    baseline: str
    reference: str
    ranking: pd.DataFrame
    representatives: list[str]
    informative: dict[str, PairedTest]
    study_meaningfulness: dict[str, Meaningfulness]
    meaningfulness: dict[str, RankMeaningfulness]
    reference_meaningfulness: RankMeaningfulness
    meaningful: list[str]
    kruskal: DifferenceTest
    friedman: FriedmanTest
    vs_baseline: dict[str, PairedTest]
    intervals: dict[str, dict[str, Interval]]
    undecided: dict[str, float]
    seed_table: pd.DataFrame
    representative_counts: pd.DataFrame
    verdict: Verdict
    alpha: float

    def to_dict(self) -> dict:
        """``stats.json``: ``representatives`` (the list navigate drives) and every test."""
        return {
            "seeds": list(self.seeds),
            "representatives": list(self.representatives),
            "meaningful": list(self.meaningful),
            "no_information_reference": self.reference,
            "informative": {k: v.to_dict() for k, v in self.informative.items()},
            "meaningfulness": {k: v.to_dict() for k, v in self.meaningfulness.items()},
            "meaningfulness_study": {k: v.to_dict() for k, v in self.study_meaningfulness.items()},
            "kruskal_wallis": self.kruskal.to_dict(),
            "friedman": self.friedman.to_dict(),
            "wilcoxon_vs_baseline": {k: v.to_dict() for k, v in self.vs_baseline.items()},
            "intervals": {k: {m: i.to_dict() for m, i in v.items()} for k, v in self.intervals.items()},
            "representative_counts": self.representative_counts.to_dict(orient="records"),
            "verdict": self.verdict.to_dict(),
        }


def _seed_tables(runs: Runs, study: Sequence[str], candidates: list[str], *, threshold_px, width, reference_width,
                 tie_tolerance, baseline) -> tuple[pd.DataFrame, pd.DataFrame]:
    kw = dict(threshold_px=threshold_px, width=width, reference_width=reference_width)
    rows = []
    for name in study:
        e = runs.errors(name)
        means = [float(x.mean()) for x in e]
        fails = [failure_rate(x, **kw) for x in e]
        row = {"combination": name, "mean error [px]": float(np.mean(means)), "sd over seeds [px]": _sd(means),
               "failure rate": float(np.mean(fails)), "sd over seeds": _sd(fails)}
        row.update({f"seed {s} [px]": m for s, m in zip(runs.seeds, means)})
        rows.append(row)
    table = pd.DataFrame(rows).set_index("combination")
    picked = {n: 0 for n in candidates}
    for i, _ in enumerate(runs.seeds):
        ranked = rank_aligners({n: runs.errors(n)[i] for n in candidates}, tolerance=tie_tolerance,
                               baseline=baseline if baseline in candidates else None, **kw)
        for n in ranked.loc[ranked["representative"], "combination"]:
            picked[n] += 1
    counts = pd.DataFrame(
        [{"method": split_combination(n)[0], "aligner": split_combination(n)[1], "representative in seeds": k}
         for n, k in picked.items() if k and n != baseline],
        columns=["method", "aligner", "representative in seeds"])
    return table, counts


def _verdict(runs: Runs, meaningful: list[str], baseline: str, vs_baseline: dict[str, PairedTest],
             weights: np.ndarray, *, level: float, alpha: float, seed: int) -> Verdict:
    s_count = len(runs.seeds)
    if baseline not in runs.estimate:
        return Verdict(None, None, baseline, None, math.nan, s_count, 0, 0, note=f"no {baseline} to compare with")
    if not meaningful:
        return Verdict(None, None, baseline, None, math.nan, s_count, 0, 0,
                       note="no representative passed the calibrated meaningfulness test")
    mean = {n: float(runs.errors(n).mean()) for n in meaningful}
    best = min(meaningful, key=lambda n: mean[n])
    # a landmark combination is one with a mask method: the other baselines (none-sift beside none-aliked) are not
    baseline_method = split_combination(baseline)[0]
    landmark = [n for n in meaningful if split_combination(n)[0] != baseline_method]
    compared = best if best in landmark else (min(landmark, key=lambda n: mean[n]) if landmark else None)
    if compared is None:
        return Verdict(best, None, baseline, None, math.nan, s_count, 0, 0,
                       note="no landmark combination passed the calibrated meaningfulness test, only baselines")
    diff = runs.errors(compared) - runs.errors(baseline)
    interval = bootstrap_mean(diff, runs.places, weights, level=level)
    per_seed = {n: runs.errors(n).mean(axis=1) for n in meaningful}
    better = int(np.sum(per_seed[compared] < per_seed[baseline]))
    best_in = int(np.sum([per_seed[compared][i] <= min(v[i] for v in per_seed.values()) for i in range(s_count)]))
    test = vs_baseline.get(compared)
    by_condition = {}
    if runs.conditions is not None:
        for cond in pd.unique(runs.conditions):
            mask = runs.conditions == cond
            places = runs.places[mask]
            sub = {n: runs.errors(n)[:, mask] for n in meaningful}
            cbest = min(meaningful, key=lambda n: float(sub[n].mean()))
            ccomp = cbest if cbest != baseline else (min(landmark, key=lambda n: float(sub[n].mean())))
            _, labels = place_codes(places)
            w = place_bootstrap_weights(labels.size, n_resamples=weights.shape[0], seed=seed)
            ci = bootstrap_mean(sub[ccomp] - sub[baseline], places, w, level=level)
            pm = {n: place_means(sub[n], places) for n in (ccomp, baseline)}
            wt = wilcoxon_tests(pm, baseline, alpha=alpha, alternative="two-sided", include=[ccomp])
            by_condition[str(cond)] = {
                "best": cbest, "compared": ccomp, "n_pairs": int(mask.sum()), "difference": ci.to_dict(),
                "p_value": _json_float(wt[ccomp].p_value) if ccomp in wt else None,
            }
    return Verdict(best, compared, baseline, interval, test.p_adjusted if test else math.nan, s_count, better,
                   best_in, by_condition)


def analyse(
    runs: Runs,
    *,
    study: Sequence[str],
    baseline: str,
    reference: str,
    threshold_px: float,
    width: float,
    reference_width: float,
    tie_tolerance: float,
    alpha: float,
    n_permutations: int,
    n_resamples: int,
    level: float,
    seed: int,
) -> Analysis:
    """The report's statistics (module docstring) on ``runs`` (which must hold ``reference``, see
    :meth:`Runs.with_constant`).

    Parameters
    ----------
    study : sequence of str
        The combinations the representatives are picked from, in the pipeline's order (exact ties go to the first);
        extra aligners are scored and screened against the reference but not ranked.
    baseline, reference : str
        The SIFT baseline and the no-information reference.
    threshold_px, width, reference_width, tie_tolerance : float
        As in :func:`~landmarks.evaluate.stats.rank_aligners`.
    alpha : float
        Family-wise level of every family of tests.
    n_permutations, n_resamples, level, seed : int, int, float, int
        Permutations of the calibrated test, bootstrap resamples and interval level, and the seed of both.
    """
    kw = dict(threshold_px=threshold_px, width=width, reference_width=reference_width)
    t = scale_px(threshold_px, width, reference_width)
    names = [n for n in runs.estimate if n != reference]
    study = [n for n in study if n in runs.estimate]
    pm = {n: place_means(runs.errors(n), runs.places) for n in runs.estimate}

    informative = wilcoxon_tests(pm, reference, alpha=alpha, alternative="less", include=names)
    candidates = [n for n in study if n == baseline or informative[n].significant]
    base = baseline if baseline in candidates else None
    ranking = rank_aligners({n: runs.errors(n).ravel() for n in candidates}, tolerance=tie_tolerance,
                            baseline=base, **kw)
    reps = ranking.loc[ranking["representative"], "combination"].tolist()

    first = {n: (runs.estimate[n][0], runs.gt) for n in reps}
    study_tests = meaningfulness_tests(first, alpha=alpha, include=reps, **kw)
    calibrated = rank_meaningfulness_tests({n: (runs.estimate[n], runs.gt) for n in reps}, places=runs.places,
                                           alpha=alpha, n_permutations=n_permutations, seed=seed, include=reps)
    ref_test = rank_meaningfulness_test(runs.estimate[reference], runs.gt, places=runs.places,
                                        alpha=sidak_level(alpha, max(1, len(reps))), n_permutations=n_permutations,
                                        seed=seed, combination=reference)
    meaningful = [n for n in reps if calibrated[n].passed]
    kruskal = difference_test({n: runs.errors(n)[0] for n in reps}, include=[n for n in reps if study_tests[n].passed],
                              alpha=alpha)
    friedman = friedman_test(pm, alpha=alpha, include=meaningful)
    vs_baseline = (wilcoxon_tests(pm, baseline, alpha=alpha, alternative="two-sided",
                                  include=[n for n in meaningful if n != baseline]) if baseline in pm else {})

    _, labels = place_codes(runs.places, runs.gt.size)
    weights = place_bootstrap_weights(labels.size, n_resamples=n_resamples, seed=seed)
    intervals = {}
    for n in runs.estimate:
        e = runs.errors(n)
        intervals[n] = {"mean_error_px": bootstrap_mean(e, runs.places, weights, level=level),
                        "failure_rate": bootstrap_mean((e > t).astype(float), runs.places, weights, level=level)}
    undecided = {n: float(np.mean(~runs.ok[n].astype(bool))) for n in runs.estimate}
    seed_table, counts = _seed_tables(runs, study, candidates, tie_tolerance=tie_tolerance, baseline=baseline, **kw)
    verdict = _verdict(runs, meaningful, baseline, vs_baseline, weights, level=level, alpha=alpha, seed=seed)
    return Analysis(list(runs.seeds), baseline, reference, ranking, reps, informative, study_tests, calibrated,
                    ref_test, meaningful, kruskal, friedman, vs_baseline, intervals, undecided, seed_table, counts,
                    verdict, float(alpha))
