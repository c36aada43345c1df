"""The report's tables as pandas DataFrames, and a dependency-free markdown renderer for them.

Tables 1-3 use readable column names with units (they are printed as they are); :func:`scores_table` keeps the
:class:`~landmarks.evaluate.errors.Scores` field names (it is the machine-readable table of every combination).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, fields

import numpy as np
import pandas as pd

from landmarks.evaluate.errors import Scores
from landmarks.evaluate.stats import Meaningfulness


def _scores_by_name(scores: Mapping[str, Scores] | Iterable[Scores]) -> dict[str, Scores]:
    items = scores.values() if isinstance(scores, Mapping) else scores
    return {s.combination: s for s in items}


def _select(scores: dict[str, Scores], representatives: Iterable[str] | None) -> list[Scores]:
    names = list(scores) if representatives is None else list(representatives)
    missing = [n for n in names if n not in scores]
    if missing:
        raise KeyError(f"no scores for {missing}")
    return [scores[n] for n in names]


def scores_table(scores: Mapping[str, Scores] | Iterable[Scores]) -> pd.DataFrame:
    """Every combination with every :class:`Scores` field (NaN kept as NaN), indexed by ``combination``."""
    rows = [asdict(s) for s in _scores_by_name(scores).values()]
    cols = [f.name for f in fields(Scores)]
    return pd.DataFrame(rows, columns=cols).set_index("combination")


def meaningfulness_table(results: Mapping[str, Meaningfulness] | Iterable[Meaningfulness]) -> pd.DataFrame:
    """Table 1: the meaningfulness test of each representative, indexed by ``combination``.

    Columns ``pairs used`` (of ``pairs``), ``slope``, ``intercept``, ``R2``, ``F``, ``p``, ``alpha_S`` (the
    Šidák-corrected level), ``meaningful`` (bool) and ``note``.
    """
    items = results.values() if isinstance(results, Mapping) else results
    rows = [
        {
            "combination": r.combination,
            "pairs": r.n_pairs,
            "pairs used": r.n_used,
            "slope": r.slope,
            "intercept": r.intercept,
            "R2": r.r_squared,
            "F": r.f_value,
            "p": r.p_value,
            "alpha_S": r.alpha,
            "meaningful": r.passed,
            "note": r.note,
        }
        for r in items
    ]
    cols = ["combination", "pairs", "pairs used", "slope", "intercept", "R2", "F", "p", "alpha_S", "meaningful"]
    return pd.DataFrame(rows, columns=cols + ["note"]).set_index("combination")


def error_table(
    scores: Mapping[str, Scores] | Iterable[Scores], representatives: Iterable[str] | None = None
) -> pd.DataFrame:
    """Table 2: mean absolute error per representative, ascending (NaN last), with median and failure rate.

    Columns ``mean error [px]``, ``median error [px]``, ``failure rate`` (a fraction), ``pairs``; errors in
    pixels at each combination's evaluation width.
    """
    rows = [
        {
            "combination": s.combination,
            "mean error [px]": s.mean_error_px,
            "median error [px]": s.median_error_px,
            "failure rate": s.failure_rate,
            "pairs": s.n_pairs,
        }
        for s in _select(_scores_by_name(scores), representatives)
    ]
    cols = ["combination", "mean error [px]", "median error [px]", "failure rate", "pairs"]
    df = pd.DataFrame(rows, columns=cols).set_index("combination")
    return df.sort_values("mean error [px]", kind="stable", na_position="last")


def timing_table(
    scores: Mapping[str, Scores] | Iterable[Scores], representatives: Iterable[str] | None = None
) -> pd.DataFrame:
    """Table 3: mean seconds per pair in detection (the network) and in matching, their total, and FPS.

    Rows in ``representatives`` order (default: all, in input order).
    """
    rows = [
        {
            "combination": s.combination,
            "detection [s]": s.detection_s,
            "matching [s]": s.matching_s,
            "total [s]": s.total_s,
            "FPS": s.fps,
        }
        for s in _select(_scores_by_name(scores), representatives)
    ]
    cols = ["combination", "detection [s]", "matching [s]", "total [s]", "FPS"]
    return pd.DataFrame(rows, columns=cols).set_index("combination")


def cross_dataset_table(
    scores_by_dataset: Mapping[str, Mapping[str, Scores] | Iterable[Scores]],
    metrics: Iterable[str] = ("mean_error_px", "failure_rate"),
) -> pd.DataFrame:
    """Summary across datasets: rows are combinations, columns ``(dataset, metric)``.

    Parameters
    ----------
    scores_by_dataset : mapping of str to scores
        ``{dataset: scores of its combinations}``.
    metrics : iterable of str
        :class:`Scores` field names to show per dataset.

    Returns
    -------
    DataFrame
        Indexed by combination (order of first appearance over the datasets), with a two-level column index
        ``(dataset, metric)``; NaN where a dataset lacks a combination.
    """
    metrics = list(metrics)
    known = {f.name for f in fields(Scores)}
    if unknown := [m for m in metrics if m not in known]:
        raise ValueError(f"unknown Scores fields {unknown}")
    frames = {ds: scores_table(sc)[metrics] for ds, sc in scores_by_dataset.items()}
    if not frames:
        return pd.DataFrame(columns=pd.MultiIndex.from_arrays([[], []], names=["dataset", "metric"]))
    order = list(dict.fromkeys(c for f in frames.values() for c in f.index))
    out = pd.concat(frames, axis=1, names=["dataset", "metric"]).reindex(order)
    out.index.name = "combination"
    return out


def _cell(v, floatfmt: str, na_rep: str) -> str:
    if v is None or (isinstance(v, float | np.floating) and math.isnan(v)):
        return na_rep
    if isinstance(v, bool | np.bool_):
        return "yes" if v else "no"
    if isinstance(v, float | np.floating):
        return format(float(v), floatfmt)
    return str(v)


def to_markdown(df: pd.DataFrame, *, floatfmt: str = ".4g", index: bool = True, na_rep: str = "n/a") -> str:
    """Render a DataFrame as a GitHub-flavoured markdown table (no ``tabulate`` needed).

    Parameters
    ----------
    df : DataFrame
        Multi-level column labels are joined with ``" / "``.
    floatfmt : str
        Format spec for floats (``format(x, floatfmt)``); booleans print as yes/no.
    index : bool
        Whether to include the index as the first column (headed by its name).
    na_rep : str
        Text for NaN and None.

    Returns
    -------
    str
        One line per row, numeric columns right-aligned, ``|`` in cells escaped; ends with a newline.
    """

    def label(c) -> str:
        return " / ".join(str(x) for x in c) if isinstance(c, tuple) else str(c)

    header = [label(c) for c in df.columns]
    numeric = [pd.api.types.is_numeric_dtype(df[c]) and not pd.api.types.is_bool_dtype(df[c]) for c in df.columns]
    body = [[_cell(v, floatfmt, na_rep) for v in row] for row in df.itertuples(index=False, name=None)]
    if index:
        header = [label(df.index.name) if df.index.name is not None else ""] + header
        numeric = [False] + numeric
        body = [[label(i)] + row for i, row in zip(df.index, body)]
    body = [[c.replace("|", "\\|") for c in row] for row in body]
    header = [c.replace("|", "\\|") for c in header]
    widths = [max([3, len(h)] + [len(r[j]) for r in body]) for j, h in enumerate(header)]

    def line(cells, right) -> str:
        return "| " + " | ".join(c.rjust(w) if r else c.ljust(w) for c, w, r in zip(cells, widths, right)) + " |"

    rule = "| " + " | ".join("-" * (w - 1) + ":" if r else "-" * w for w, r in zip(widths, numeric)) + " |"
    return "\n".join([line(header, numeric), rule] + [line(r, numeric) for r in body]) + "\n"


# --------------------------------------------------------------------------------------------------------------
# The report's tables with the calibrated statistics (landmarks.evaluate.analysis)


def _ci(interval, fmt: str = ".2f", scale: float = 1.0) -> str:
    if interval is None or not (math.isfinite(interval.low) and math.isfinite(interval.high)):
        return "n/a"
    return f"[{format(interval.low * scale, fmt)}, {format(interval.high * scale, fmt)}]"


def calibrated_meaningfulness_table(analysis) -> pd.DataFrame:
    """Table 1: per representative, then the no-information reference, the calibrated test beside the study's.

    Columns: ``undecided`` (share of pairs), the screen against the constant (``vs constant: diff [px]`` per-place
    mean error difference, its Holm ``p``), the calibrated test (``rho``, ``p``, ``alpha_S``, ``meaningful``) and the
    study's (``study: slope``, ``study: p``, ``study: meaningful``; OLS within the threshold, two-sided, first seed).
    """
    rows = []
    for name in list(analysis.representatives) + [analysis.reference]:
        cal = analysis.meaningfulness.get(name, analysis.reference_meaningfulness if name == analysis.reference else None)
        study = analysis.study_meaningfulness.get(name)
        inf = analysis.informative.get(name)
        rows.append({
            "combination": name + (" (no-information reference)" if name == analysis.reference else ""),
            "undecided": analysis.undecided[name],
            "vs constant: diff [px]": inf.mean_difference_px if inf else math.nan,
            "vs constant: p (Holm)": inf.p_adjusted if inf else math.nan,
            "rho": cal.rho,
            "p": cal.p_value,
            "alpha_S": cal.alpha,
            "meaningful": cal.passed,
            "study: slope": study.slope if study else math.nan,
            "study: p": study.p_value if study else math.nan,
            "study: meaningful": study.passed if study else False,
            "note": cal.note or (study.note if study else ""),
        })
    return pd.DataFrame(rows).set_index("combination")


def interval_error_table(analysis, scores: Mapping[str, Scores]) -> pd.DataFrame:
    """Table 2: representatives and the no-information reference, ascending mean error, with bootstrap intervals.

    With several seeds, ``sd over seeds [px]`` is the standard deviation of the seeds' mean errors.
    """
    level = None
    rows = []
    for name in list(analysis.representatives) + [analysis.reference]:
        iv = analysis.intervals[name]
        level = iv["mean_error_px"].level
        s = scores[name]
        row = {
            "combination": name + (" (no-information reference)" if name == analysis.reference else ""),
            "mean error [px]": iv["mean_error_px"].estimate,
            "mean CI [px]": _ci(iv["mean_error_px"]),
            "median error [px]": s.median_error_px,
            "failure rate": iv["failure_rate"].estimate,
            "failure CI": _ci(iv["failure_rate"], ".3f"),
            "undecided": analysis.undecided[name],
            "pairs": s.n_pairs // max(1, len(analysis.seeds)),
        }
        if len(analysis.seeds) > 1 and name in analysis.seed_table.index:
            row["sd over seeds [px]"] = analysis.seed_table.loc[name, "sd over seeds [px]"]
        rows.append(row)
    df = pd.DataFrame(rows).set_index("combination").sort_values("mean error [px]", kind="stable")
    df.attrs["level"] = level
    return df


def paired_tests_table(analysis) -> pd.DataFrame:
    """Each meaningful representative against the baseline: per-place mean difference, Wilcoxon p, Holm p."""
    rows = [{"combination": t.combination, "places": t.n_places, "diff vs baseline [px]": t.mean_difference_px,
             "W": t.statistic, "p": t.p_value, "p (Holm)": t.p_adjusted, "differs": t.significant, "note": t.note}
            for t in analysis.vs_baseline.values()]
    cols = ["combination", "places", "diff vs baseline [px]", "W", "p", "p (Holm)", "differs", "note"]
    return pd.DataFrame(rows, columns=cols).set_index("combination")


def fair_timing_table(scores: Mapping[str, Mapping], representatives: Iterable[str]) -> pd.DataFrame:
    """Table 3 from ``scores.json`` entries: the per-pair figure (``seconds``: the query side only; every method's
    map side, SIFT's keypoints and descriptors too, is computed once at teach time) and beside it the per-call
    figure (``seconds + map_s``: both sides, as one call of the aligner would take; n/a when the alignment files
    carry no ``map_s``)."""
    rows = []
    for name in representatives:
        d = scores[name]
        nan = lambda k: math.nan if d.get(k) is None else float(d[k])  # noqa: E731
        per_pair = nan("per_pair_s")
        if math.isnan(per_pair):
            per_pair = nan("total_s")
        rows.append({
            "combination": name,
            "detection [s]": nan("detection_s"),
            "matching [s]": nan("matching_s"),
            "per pair [s]": per_pair,
            "FPS": 1.0 / per_pair if per_pair > 0 else math.nan,
            "map side [s]": nan("map_s"),
            "per call [s]": nan("per_call_s"),
        })
    cols = ["combination", "detection [s]", "matching [s]", "per pair [s]", "FPS", "map side [s]", "per call [s]"]
    return pd.DataFrame(rows, columns=cols).set_index("combination")


def timing_markdown(representatives: Iterable[str], score_dicts: Mapping[str, Mapping]) -> list[str]:
    """Table 3 (``timing.md``, beside the report: seconds differ on every run, so they stay out of ``report.md``)
    and every combination's seconds per pair, from the score entries with their timings merged
    (``landmarks.artifacts.timings.read_scores``)."""
    every = pd.DataFrame([{"combination": k, "per pair [s]": d.get("per_pair_s", d.get("total_s")),
                           "FPS": d.get("fps"), "map side [s]": d.get("map_s")} for k, d in score_dicts.items()],
                         columns=["combination", "per pair [s]", "FPS", "map side [s]"]).set_index("combination")
    return [
        "## Table 3: seconds per pair and frames per second per representative",
        "",
        "Every method's map side (landmark detections, and SIFT's keypoints and descriptors too) is computed once "
        "at teach time, as a robot stores it: `per pair` is the query side only (the `seconds` column of the "
        "alignment timing files: the query's network and the matching), and FPS is its inverse. `per call` adds the "
        "map image's teach-time seconds (`map_s`), the cost of one aligner call with nothing stored (n/a when the "
        "timing files carry no `map_s`).",
        "",
        to_markdown(fair_timing_table(score_dicts, representatives)),
        "",
        "## Every combination",
        "",
        to_markdown(every),
        "",
    ]


def verdict_markdown(analysis) -> str:
    """The report's opening paragraph: the best combination, its difference from the baseline with the interval and
    the paired test's p-value, per condition when the pairs carry one, and whether it holds across seeds."""
    v = analysis.verdict
    if v.best is None or v.compared is None:
        return f"Verdict: no conclusion: {v.note}."
    iv = v.difference
    level = f"{100 * iv.level:g} %"
    lead = (f"Verdict: the best combination is {v.best}" if v.best == v.compared else
            f"Verdict: the best combination is the baseline {v.best}; the best landmark combination is {v.compared}")
    sign = "lower" if iv.estimate < 0 else "higher"
    p = "n/a" if not math.isfinite(v.p_value) else format(v.p_value, ".3g")
    established = (iv.high < 0 or iv.low > 0) and math.isfinite(v.p_value) and v.p_value <= analysis.alpha
    text = (f"{lead}: its mean error is {abs(iv.estimate):.2f} px {sign} than {v.baseline}'s (difference "
            f"{iv.estimate:+.2f} px, {level} bootstrap interval {_ci(iv)} px, places resampled; Wilcoxon signed-rank "
            f"test on per-place mean errors, Holm-adjusted p = {p}): the difference is "
            + ("established" if established else "not established") + f" at the {analysis.alpha:g} level.")
    if v.n_seeds > 1:
        text += (f" Across the {v.n_seeds} training seeds it is lower than {v.baseline} in {v.seeds_better} and the "
                 f"best meaningful representative in {v.seeds_best}; it "
                 + ("holds across seeds." if v.seeds_better == (v.n_seeds if iv.estimate < 0 else 0)
                    else "does not hold in every seed."))
    else:
        text += " One training seed only: whether it holds across seeds is not measured (`pipeline.seeds`)."
    for cond, c in v.by_condition.items():
        d = c["difference"]
        text += (f" On {cond} pairs ({c['n_pairs']}): best {c['best']}; {c['compared']} - {v.baseline} "
                 f"{d['estimate']:+.2f} px [{d['low']:.2f}, {d['high']:.2f}], Wilcoxon p = "
                 + ("n/a" if c["p_value"] is None else f"{c['p_value']:.3g}") + " (uncorrected).")
    return text


def statistics_markdown(analysis, scores: Mapping[str, Scores]) -> list[str]:
    """The report's statistics sections as markdown lines: Table 1 (both meaningfulness tests), the tests of
    difference, Table 2 with intervals, and the seeds (Table 3, the timing, is :func:`timing_markdown`'s: a file of
    its own).

    ``scores`` are the :class:`Scores` of ``scores.json``.
    """
    a = analysis
    level = next(iter(a.intervals.values()))["mean_error_px"].level if a.intervals else 0.95
    pct = f"{100 * level:g} %"
    n_reps = len(a.representatives)
    units = "places (a pair's place is its map image's place; a place's mean error over its pairs and the seeds)"
    kw = a.kruskal
    kw_text = f"H = {kw.h:.3f}, p = {kw.p_value:.3g}" if kw.note == "" else kw.note
    fr = a.friedman
    fr_text = f"Q = {fr.statistic:.3f}, p = {fr.p_value:.3g}" if fr.note == "" else fr.note
    not_informative = [n for n, t in a.informative.items() if not t.significant]
    lines = [
        f"## Table 1: is the estimate meaningful? ({n_reps} representatives, Šidák level over {n_reps})",
        "",
        "`meaningful` is the calibrated test: one-sided Spearman rank correlation of estimate and ground truth on all "
        "pairs, p-value from permutations of the ground truth that move whole places (exact whatever the failures "
        "look like). `study:` columns are the study's test, kept for comparison: OLS of estimate on ground truth "
        "after removing the pairs beyond the failure threshold, two-sided F-test (on the first seed) - it selects "
        "pairs on the outcome and passes estimates that carry no information (benchmarks/calibration.py). "
        "`vs constant`: per-place mean error minus the constant estimate's (shift "
        f"0, the last row), one-sided Wilcoxon on {units}, Holm over all combinations; `undecided`: share of pairs "
        "the aligner could not decide (scored at 0).",
        "",
        to_markdown(calibrated_meaningfulness_table(a)),
        "",
        "Carrying no information (not better than the constant estimate; never representatives): "
        + (", ".join(not_informative) if not_informative else "none") + ".",
        "",
        "## Tests of difference",
        "",
        f"- Study's Kruskal-Wallis on the pairs' absolute errors (first seed) across the {len(kw.groups)} "
        f"representatives that pass the study's test: {kw_text}",
        f"- Friedman test across the {len(fr.groups)} meaningful representatives, on {units}: {fr_text}",
        f"- Wilcoxon signed-rank test of each meaningful representative against {a.baseline}, two-sided, on "
        "per-place mean errors, Holm-corrected over the family:",
        "",
        to_markdown(paired_tests_table(a)) if a.vs_baseline else "(no representative to compare)\n",
        "",
        f"## Table 2: mean absolute error per representative ({pct} bootstrap intervals, places resampled)",
        "",
        to_markdown(interval_error_table(a, scores)),
        "",
    ]
    if len(a.seeds) > 1:
        seeds = ", ".join(str(s) for s in a.seeds)
        lines += [
            f"## Seeds: {len(a.seeds)} trainings (seeds {seeds})",
            "",
            "Mean error and failure rate per combination as mean and sd over the seeds; the representatives above "
            "are picked on the seed-averaged F(T) and area under F. How often each aligner is its method's "
            "representative when each seed is ranked alone:",
            "",
            to_markdown(a.representative_counts, index=False),
            "",
            to_markdown(a.seed_table),
            "",
        ]
    return lines


def condition_table(errors: Mapping[str, np.ndarray], conditions, names: Iterable[str], threshold_px: float) -> pd.DataFrame:
    """Per combination and pair condition: pairs, mean and median absolute error, failure rate (error above
    ``threshold_px``, in the errors' pixels).

    ``errors``: combination -> (S, N) or (N,) absolute errors (rows: seeds); ``conditions``: (N,) labels per pair
    (e.g. "night-day"). Rows (combination, condition), conditions in order of appearance, then "all".
    """
    conditions = np.asarray(conditions).astype(str)
    labels = list(dict.fromkeys(conditions.tolist()))
    rows = []
    for name in names:
        e = np.atleast_2d(np.asarray(errors[name], dtype=float))
        for label in labels + ["all"]:
            sub = e if label == "all" else e[:, conditions == label]
            rows.append({"combination": name, "condition": label, "n_pairs": sub.shape[1],
                         "mean_error_px": float(sub.mean()), "median_error_px": float(np.median(sub)),
                         "failure_rate": float(np.mean(sub > threshold_px))})
    return pd.DataFrame(rows).set_index(["combination", "condition"])
