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
