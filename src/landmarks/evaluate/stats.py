"""Which aligner represents each mask method, whether its estimates mean anything, and whether they differ.

The study's procedure, in order:

1. :func:`select_representatives` picks one aligner per mask method (plus the SIFT baseline).
2. :func:`meaningfulness_tests` checks, per representative, that its estimate follows the ground truth: an OLS
   regression of estimate on ground truth (failures removed) whose slope must differ from zero at a
   Šidák-corrected level (Table 1).
3. :func:`difference_test` asks whether the representatives that passed differ in absolute error
   (Kruskal-Wallis).

Pixel thresholds are given at ``reference_width`` and scaled to ``width``, as in
:mod:`landmarks.evaluate.errors`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import pandas as pd
import scipy.stats
import statsmodels.api as sm
from statsmodels.stats.multitest import multipletests

from landmarks.evaluate.errors import (
    BASELINE,
    _combination_column,
    absolute_errors,
    area_under_cdf,
    clipped_mean_error,
    errors_by_combination,
    failure_rate,
    json_record,
    scale_px,
    split_combination,
)

# --------------------------------------------------------------------------------------------------------------
# Representatives


def rank_aligners(
    errors,
    *,
    threshold_px: float,
    width: float | None = None,
    reference_width: float | None = None,
    tolerance: float = 0.0,
    baseline: str | None = BASELINE,
) -> pd.DataFrame:
    """Rank the aligners of every mask method and mark the representatives.

    Within a mask method ``m`` the representative is the aligner with the highest ``F_m(T)``. Aligners within
    ``tolerance`` of that best ``F_m(T)`` are tied, and the tie goes to the largest area under ``F`` up to ``T``
    (equivalently the smallest mean clipped error ``mean(min(e, T))``); a remaining exact tie goes to the
    combination listed first. The ``baseline`` is a representative whenever it is present, in addition to its
    method's winner.

    Parameters
    ----------
    errors : mapping of str to array_like, or DataFrame
        Absolute errors per combination; see :func:`~landmarks.evaluate.errors.errors_by_combination`.
    threshold_px : float
        Failure threshold at ``reference_width``.
    width, reference_width : float
        Evaluation and reference widths in pixels.
    tolerance : float
        Absolute tolerance on ``F(T)`` (a probability) within which aligners count as tied; 0 means exact ties.
    baseline : str or None
        The combination that is always a representative; None for none.

    Returns
    -------
    DataFrame
        One row per combination, input order, columns ``combination, method, aligner, f_at_threshold,
        clipped_mean_error_px, auc_at_threshold, rank`` (1 = best within its method; NaN for a combination
        without errors) and ``representative`` (bool).
    """
    errs = errors_by_combination(errors)
    kw = dict(threshold_px=threshold_px, width=width, reference_width=reference_width)
    rows = []
    for name, e in errs.items():
        method, aligner = split_combination(name)
        rows.append(
            {
                "combination": name,
                "method": method,
                "aligner": aligner,
                "f_at_threshold": 1.0 - failure_rate(e, **kw),
                "clipped_mean_error_px": clipped_mean_error(e, **kw),
                "auc_at_threshold": area_under_cdf(e, **kw),
            }
        )
    df = pd.DataFrame(
        rows,
        columns=["combination", "method", "aligner", "f_at_threshold", "clipped_mean_error_px", "auc_at_threshold"],
    )
    df["rank"] = np.nan
    df["representative"] = False
    df["_pos"] = np.arange(len(df))
    for _, group in df.groupby("method", sort=False):
        scored = group[group["f_at_threshold"].notna()]
        if scored.empty:
            continue
        tied = scored["f_at_threshold"] >= scored["f_at_threshold"].max() - tolerance
        # Tied aligners first, by AUC then F; the rest by F then AUC; input position settles exact ties.
        desc = [False, False, True]
        ranked = pd.concat(
            [
                scored[tied].sort_values(["auc_at_threshold", "f_at_threshold", "_pos"], ascending=desc),
                scored[~tied].sort_values(["f_at_threshold", "auc_at_threshold", "_pos"], ascending=desc),
            ]
        )
        df.loc[ranked.index, "rank"] = np.arange(1, len(ranked) + 1)
        df.loc[ranked.index[0], "representative"] = True
    if baseline is not None:
        df.loc[df["combination"] == baseline, "representative"] = True
    return df.drop(columns="_pos")


def select_representatives(
    errors,
    *,
    threshold_px: float,
    width: float | None = None,
    reference_width: float | None = None,
    tolerance: float = 0.0,
    baseline: str | None = BASELINE,
) -> list[str]:
    """The representative combinations (one per mask method, plus the baseline), in input order.

    See :func:`rank_aligners` for the rule and the parameters.
    """
    df = rank_aligners(
        errors,
        threshold_px=threshold_px,
        width=width,
        reference_width=reference_width,
        tolerance=tolerance,
        baseline=baseline,
    )
    return df.loc[df["representative"], "combination"].tolist()


# --------------------------------------------------------------------------------------------------------------
# Meaningfulness (Table 1)


def sidak_level(alpha: float, n: int) -> float:
    """Šidák-corrected per-test level ``alpha_S = 1 - (1 - alpha)^(1/n)`` for ``n`` independent tests.

    With it, the probability of at least one false rejection among ``n`` independent true null hypotheses is
    exactly ``alpha``.
    """
    if not 0 < alpha < 1:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    if n < 1:
        raise ValueError(f"need at least one test, got n={n}")
    return 1.0 - (1.0 - alpha) ** (1.0 / n)


@dataclass(frozen=True)
class Meaningfulness:
    """Result of the meaningfulness test of one combination (one row of Table 1).

    Attributes
    ----------
    combination : str
    n_pairs, n_used : int
        Pairs given, and pairs left after removing failures (``e > T``).
    slope, intercept, r_squared : float
        OLS fit ``estimate = intercept + slope * gt`` on the pairs used.
    f_value, p_value : float
        F statistic of the regression and its p-value (slope = 0 under the null).
    alpha : float
        The level the p-value is compared with (Šidák-corrected in :func:`meaningfulness_tests`).
    passed : bool
        ``p_value <= alpha`` (statsmodels' rejection rule); False whenever the test is undefined.
    note : str
        Why the test is undefined (``""`` otherwise).
    """

    combination: str
    n_pairs: int
    n_used: int
    slope: float
    intercept: float
    r_squared: float
    f_value: float
    p_value: float
    alpha: float
    passed: bool
    note: str = ""

    def to_dict(self) -> dict:
        """Plain JSON-friendly values, NaN and infinities as ``None``."""
        return json_record(self)


def meaningfulness_test(
    estimate,
    gt,
    *,
    alpha: float = 0.05,
    combination: str = "",
    threshold_px: float,
    width: float | None = None,
    reference_width: float | None = None,
) -> Meaningfulness:
    """Does the estimate follow the ground truth? OLS of estimate on ground truth, F-test of the slope.

    Pairs with ``e = |a - g| > T`` are removed first: failures are outliers of an otherwise linear relation and
    would dominate a least-squares fit. The model is ``a = b0 + b1 g + noise`` (statsmodels OLS with an added
    constant). With one regressor and an intercept, the regression F-test (``f_pvalue``) tests ``b1 = 0`` and
    equals the two-sided t-test of the slope (``F = t^2``).

    Parameters
    ----------
    estimate, gt : array_like of float, shape (N,)
        Estimated and ground-truth shifts in pixels at ``width``.
    alpha : float
        Level to compare the p-value with (pass the Šidák-corrected level for several tests).
    combination : str
        Name carried into the result.
    threshold_px, width, reference_width : float
        Failure threshold at ``reference_width``; widths in pixels.

    Returns
    -------
    Meaningfulness
        Degenerate inputs never raise: fewer than 3 pairs left (two points fit a line exactly, leaving no residual
        degree of freedom), a constant ground truth (slope unidentifiable) or a constant estimate (F = 0/0) give NaN
        statistics where undefined, ``passed=False`` and a ``note``.
    """
    a = np.asarray(estimate, dtype=float).reshape(-1)
    g = np.asarray(gt, dtype=float).reshape(-1)
    e = absolute_errors(a, g)
    keep = e <= scale_px(threshold_px, width, reference_width)
    a, g = a[keep], g[keep]
    base = dict(combination=combination, n_pairs=int(e.size), n_used=int(a.size), alpha=float(alpha))

    def undefined(note: str, slope: float = math.nan, intercept: float = math.nan) -> Meaningfulness:
        untested = dict(r_squared=math.nan, f_value=math.nan, p_value=math.nan, passed=False)
        return Meaningfulness(**base, slope=slope, intercept=intercept, **untested, note=note)

    if a.size < 3:
        return undefined(f"only {a.size} pairs within the failure threshold; need at least 3")
    if np.ptp(g) == 0:
        return undefined("constant ground truth: the slope is not identifiable")
    # has_constant="add": statsmodels would otherwise skip the intercept column if it considered g constant.
    fit = sm.OLS(a, sm.add_constant(g, has_constant="add")).fit()
    intercept, slope = (float(v) for v in fit.params)
    if np.ptp(a) == 0:
        # A constant estimate (e.g. an aligner that never decides and reports 0.0): slope 0 exactly, F = 0/0.
        return undefined("constant estimate: it does not follow the ground truth", slope=slope, intercept=intercept)
    with np.errstate(divide="ignore", invalid="ignore"):
        f_value, p_value = float(fit.fvalue), float(fit.f_pvalue)
    passed = bool(np.isfinite(p_value) and p_value <= alpha)
    fitted = dict(slope=slope, intercept=intercept, r_squared=float(fit.rsquared), f_value=f_value, p_value=p_value)
    return Meaningfulness(**base, **fitted, passed=passed)


def _pairs_by_combination(data) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    if isinstance(data, pd.DataFrame):
        comb = _combination_column(data)
        return {
            str(k): (rows["estimate"].to_numpy(dtype=float), rows["gt"].to_numpy(dtype=float))
            for k, rows in data.groupby(comb, sort=False)
        }
    return {str(k): (np.asarray(v[0], dtype=float), np.asarray(v[1], dtype=float)) for k, v in data.items()}


def meaningfulness_tests(
    data,
    *,
    alpha: float = 0.05,
    include: Iterable[str] | None = None,
    threshold_px: float,
    width: float | None = None,
    reference_width: float | None = None,
) -> dict[str, Meaningfulness]:
    """:func:`meaningfulness_test` for every representative at the Šidák-corrected level (Table 1).

    Parameters
    ----------
    data : mapping of str to (estimate, gt), or DataFrame
        Per combination, the estimated and ground-truth shifts; or a long frame with ``combination`` (or
        ``method`` and ``aligner``), ``estimate`` and ``gt``.
    alpha : float
        Family-wise level; each of the ``n`` tests runs at ``alpha_S = sidak_level(alpha, n)``.
    include : iterable of str, optional
        The combinations to test (the representatives); default all of ``data``. ``n`` counts them all,
        including those whose test turns out undefined (they fail).

    Returns
    -------
    dict of str to Meaningfulness
        In ``include`` order (or ``data`` order).
    """
    pairs = _pairs_by_combination(data)
    names = list(pairs) if include is None else list(include)
    missing = [n for n in names if n not in pairs]
    if missing:
        raise KeyError(f"no pairs for {missing}")
    if not names:
        return {}
    alpha_s = sidak_level(alpha, len(names))
    scaling = dict(threshold_px=threshold_px, width=width, reference_width=reference_width)
    out = {n: meaningfulness_test(*pairs[n], alpha=alpha_s, combination=n, **scaling) for n in names}
    # Cross-check against statsmodels; an undefined test enters as p = 1 so it still counts in n and fails.
    p = np.array([r.p_value if np.isfinite(r.p_value) else 1.0 for r in out.values()])
    with np.errstate(divide="ignore"):  # statsmodels' corrected p-values take log(1 - p), -inf at p = 1
        reject, _, alpha_sm, _ = multipletests(p, alpha=alpha, method="sidak")
    if not math.isclose(alpha_sm, alpha_s, rel_tol=1e-12) or list(reject) != [r.passed for r in out.values()]:
        raise AssertionError(f"Šidák level disagrees with statsmodels: {alpha_s} vs {alpha_sm}")
    return out


# --------------------------------------------------------------------------------------------------------------
# Difference between representatives


@dataclass(frozen=True)
class DifferenceTest:
    """Kruskal-Wallis H test of whether the absolute errors of several combinations come from one distribution.

    Attributes
    ----------
    groups : tuple of str
        The combinations compared.
    h, p_value : float
        The H statistic (tie-corrected, as scipy computes it) and its chi-square p-value; NaN when undefined.
    alpha : float
    significant : bool
        ``p_value <= alpha``; False when undefined.
    note : str
        Why the test is undefined (``""`` otherwise).
    """

    groups: tuple[str, ...]
    h: float
    p_value: float
    alpha: float
    significant: bool
    note: str = ""

    def to_dict(self) -> dict:
        """Plain JSON-friendly values, NaN as ``None``, ``groups`` as a list."""
        d = json_record(self)
        d["groups"] = list(self.groups)
        return d


def difference_test(errors, *, include: Iterable[str] | None = None, alpha: float = 0.05) -> DifferenceTest:
    """Kruskal-Wallis test (``scipy.stats.kruskal``) across combinations on their absolute errors.

    Parameters
    ----------
    errors : mapping of str to array_like, or DataFrame
        Absolute errors per combination; see :func:`~landmarks.evaluate.errors.errors_by_combination`.
    include : iterable of str, optional
        The combinations to compare (the representatives that passed the meaningfulness test); default all.
    alpha : float
        Level for ``significant``.

    Returns
    -------
    DifferenceTest
        With fewer than 2 groups, an empty group, or all errors identical, H and p are NaN, ``significant`` is
        False and ``note`` says why.
    """
    errs = errors_by_combination(errors)
    names = list(errs) if include is None else list(include)
    samples = [errs[n] for n in names]
    nan = math.nan

    def undefined(note: str) -> DifferenceTest:
        return DifferenceTest(tuple(names), nan, nan, float(alpha), False, note)

    if len(names) < 2:
        return undefined(f"{len(names)} group(s) to compare; the test needs at least 2")
    if any(s.size == 0 for s in samples):
        return undefined("a group has no errors")
    if np.ptp(np.concatenate(samples)) == 0:
        return undefined("all errors are identical; H is undefined")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        h, p = scipy.stats.kruskal(*samples)
    h, p = float(h), float(p)
    return DifferenceTest(tuple(names), h, p, float(alpha), bool(np.isfinite(p) and p <= alpha))
