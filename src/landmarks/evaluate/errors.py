"""Per-combination error statistics: absolute errors, their empirical CDF, failure rate and timing.

A *combination* is a mask method and an aligner, named ``"<method>-<aligner>"`` (``"autodidact32-template"``,
the baseline ``"none-sift"``). For each evaluation pair ``i`` a combination gives an estimated shift ``a_i`` and
the pair has a ground truth ``g_i``, both in pixels at the evaluation width; the absolute error is
``e_i = |a_i - g_i|``.

Pixel lengths taken as parameters (thresholds, plot ranges, grid steps) are given at a *reference width*
(``rectify.reference_width`` in conf/, 320 px: the width the study's thresholds were chosen at) and scaled to the
evaluation ``width`` with :func:`scale_px`; without the two widths (the defaults) scaling is the identity. Errors
themselves are never rescaled: they are in pixels at the evaluation width.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields

import numpy as np
import pandas as pd
import scipy.stats

#: The SIFT baseline combination: always a representative, drawn dashed in figures.
BASELINE = "none-sift"


def scale_px(px: float, width: float | None = None, reference_width: float | None = None) -> float:
    """Scale a pixel length given at ``reference_width`` to an image ``width`` pixels wide.

    Without either width the length is taken as it is (the errors are at the width the length was given at);
    a caller that scales gives both (the stages: the evaluation width and ``score.reference_width``, which is
    ``rectify.reference_width``). One without the other is an error.

    Examples
    --------
    >>> scale_px(70.0, width=640, reference_width=320)
    140.0
    >>> scale_px(70.0)
    70.0
    """
    if width is None and reference_width is None:
        return float(px)
    if width is None or reference_width is None:
        raise ValueError(f"give both widths or neither, got width={width}, reference_width={reference_width}")
    if width <= 0 or reference_width <= 0:
        raise ValueError(f"widths must be positive, got width={width}, reference_width={reference_width}")
    return float(px) * float(width) / float(reference_width)


def split_combination(name: str) -> tuple[str, str]:
    """Split ``"<method>-<aligner>"`` at the first hyphen into ``(method, aligner)``.

    Mask method names therefore must not contain a hyphen (aligner names may). A name without a hyphen is a
    ``ValueError``.
    """
    method, sep, aligner = name.partition("-")
    if not sep or not method or not aligner:
        raise ValueError(f"combination name {name!r} is not of the form '<method>-<aligner>'")
    return method, aligner


def absolute_errors(estimate, gt) -> np.ndarray:
    """Absolute errors ``e_i = |a_i - g_i|``.

    Parameters
    ----------
    estimate, gt : array_like of float, shape (N,)
        Estimated and ground-truth shifts in pixels, same length, all finite.

    Returns
    -------
    errors : ndarray of float64, shape (N,)

    Raises
    ------
    ValueError
        On mismatched lengths or non-finite values. Aligners report the finite fallback 0.0 when undecided, so a
        NaN here is an upstream bug that must not be averaged away silently.
    """
    a = np.asarray(estimate, dtype=float).reshape(-1)
    g = np.asarray(gt, dtype=float).reshape(-1)
    if a.shape != g.shape:
        raise ValueError(f"estimate has {a.size} values but gt has {g.size}")
    if not (np.isfinite(a).all() and np.isfinite(g).all()):
        raise ValueError("estimate and gt must be finite (undecided aligners report 0.0, not NaN)")
    return np.abs(a - g)


def _as_errors(errors) -> np.ndarray:
    e = np.asarray(errors, dtype=float).reshape(-1)
    if not np.isfinite(e).all() or (e < 0).any():
        raise ValueError("errors must be finite and non-negative")
    return e


def ecdf(errors, t):
    """Empirical CDF ``F(t) = P(e <= t)`` (right-continuous) of the errors, evaluated at ``t``.

    Parameters
    ----------
    errors : array_like of float, shape (N,)
        Absolute errors in pixels at the evaluation width.
    t : float or array_like of float
        Where to evaluate, in the same pixels (not rescaled).

    Returns
    -------
    F : float or ndarray of float
        Same shape as ``t``; values are exactly ``k / N``. NaN where there are no errors (N = 0).
    """
    e = _as_errors(errors)
    t_arr = np.asarray(t, dtype=float)
    if e.size == 0:
        out = np.full(t_arr.shape, np.nan)
    else:
        out = scipy.stats.ecdf(e).cdf.evaluate(t_arr)
    return float(out) if out.ndim == 0 else out


def cdf_grid(
    max_t_px: float,
    step_px: float,
    *,
    width: float | None = None,
    reference_width: float | None = None,
) -> np.ndarray:
    """The evaluation grid ``0, step, 2 step, ..., max_t`` (inclusive), scaled from ``reference_width``."""
    if step_px <= 0 or max_t_px < 0:
        raise ValueError(f"need step_px > 0 and max_t_px >= 0, got {step_px}, {max_t_px}")
    n_steps = int(math.floor(max_t_px / step_px + 1e-9))  # the epsilon keeps max_t itself when it is a multiple
    return np.arange(n_steps + 1) * scale_px(step_px, width, reference_width)


def cdf_on_grid(
    errors,
    max_t_px: float,
    step_px: float,
    *,
    width: float | None = None,
    reference_width: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``F`` on :func:`cdf_grid`; returns ``(t, F(t))``, ``t`` in pixels at ``width``."""
    t = cdf_grid(max_t_px, step_px, width=width, reference_width=reference_width)
    return t, np.asarray(ecdf(errors, t), dtype=float)


def failure_rate(
    errors,
    threshold_px: float,
    *,
    width: float | None = None,
    reference_width: float | None = None,
) -> float:
    """``P(e > T) = 1 - F(T)``, ``T`` = ``threshold_px`` scaled to ``width``. NaN without errors."""
    e = _as_errors(errors)
    if e.size == 0:
        return math.nan
    return float(np.mean(e > scale_px(threshold_px, width, reference_width)))


def clipped_mean_error(
    errors,
    threshold_px: float,
    *,
    width: float | None = None,
    reference_width: float | None = None,
) -> float:
    """``mean(min(e, T))`` in pixels at ``width``: the mean error with every failure counted as ``T``."""
    e = _as_errors(errors)
    if e.size == 0:
        return math.nan
    return float(np.mean(np.minimum(e, scale_px(threshold_px, width, reference_width))))


def area_under_cdf(
    errors,
    threshold_px: float,
    *,
    width: float | None = None,
    reference_width: float | None = None,
) -> float:
    """Normalised area under the empirical CDF up to the threshold, in [0, 1].

    ``AUC = (1/T) * integral_0^T F(t) dt = 1 - mean(min(e, T)) / T``.

    The identity holds exactly for the empirical step function because
    ``integral_0^T (1 - F(t)) dt = E[min(e, T)]`` for ``e >= 0``, so no quadrature is involved. 1 means every
    error is 0; 0 means every pair failed. Larger is better, and ranking by it equals ranking by the smallest
    :func:`clipped_mean_error`.
    """
    t = scale_px(threshold_px, width, reference_width)
    if t <= 0:
        raise ValueError(f"threshold must be positive, got {threshold_px}")
    return 1.0 - clipped_mean_error(errors, threshold_px, width=width, reference_width=reference_width) / t


def mean_error_excluding_failures(
    errors,
    threshold_px: float,
    *,
    width: float | None = None,
    reference_width: float | None = None,
) -> float:
    """Mean of the errors ``e <= T`` (the pairs that did not fail); NaN when every pair failed."""
    e = _as_errors(errors)
    kept = e[e <= scale_px(threshold_px, width, reference_width)]
    return float(kept.mean()) if kept.size else math.nan


def seconds_per_pair(detection_s=None, matching_s=None) -> dict[str, float]:
    """Mean seconds per pair spent in detection (the network) and matching, their total, and FPS.

    Parameters
    ----------
    detection_s, matching_s : array_like of float, shape (N,), optional
        Seconds per pair. A missing array (or an aligner without detection, passing zeros) counts as 0 s when
        the other is given; both missing gives NaN everywhere.

    Returns
    -------
    dict
        ``detection_s``, ``matching_s``, ``total_s`` (means, seconds) and ``fps = 1 / total_s`` (pairs per
        second; ``inf`` when ``total_s`` is 0, NaN when unknown).
    """
    det = None if detection_s is None else np.asarray(detection_s, dtype=float).reshape(-1)
    mat = None if matching_s is None else np.asarray(matching_s, dtype=float).reshape(-1)
    if (det is None or det.size == 0) and (mat is None or mat.size == 0):
        return {"detection_s": math.nan, "matching_s": math.nan, "total_s": math.nan, "fps": math.nan}
    if det is None or det.size == 0:
        det = np.zeros_like(mat)
    if mat is None or mat.size == 0:
        mat = np.zeros_like(det)
    if det.shape != mat.shape:
        raise ValueError(f"detection_s has {det.size} values but matching_s has {mat.size}")
    total = float(np.mean(det + mat))
    fps = math.inf if total == 0 else 1.0 / total
    return {"detection_s": float(det.mean()), "matching_s": float(mat.mean()), "total_s": total, "fps": fps}


def _json_float(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def json_record(record) -> dict:
    """A dataclass's fields as plain JSON-ready values: floats that are NaN or infinite become ``None``."""
    return {k: _json_float(v) if isinstance(v, float) else v for k, v in asdict(record).items()}


TIMING_FIELDS = ("detection_s", "matching_s", "total_s", "fps")  # Scores' seconds (seconds_per_pair)


@dataclass(frozen=True)
class Scores:
    """The scores of one combination on one dataset.

    Attributes
    ----------
    combination, method, aligner : str
        ``"<method>-<aligner>"`` and its parts (see :func:`split_combination`).
    width : float
        Evaluation width in pixels: every ``*_px`` value below is in pixels at this width.
    threshold_px : float
        The failure threshold ``T`` scaled to ``width``.
    n_pairs, n_undecided, n_failures : int
        Pairs scored; pairs the aligner flagged ``ok=False`` (they are scored with the aligner's fallback shift,
        0.0, like any other estimate); pairs with ``e > T``.
    mean_error_px, median_error_px : float
        Mean and median absolute error over all pairs.
    f_at_threshold, failure_rate : float
        ``F(T) = P(e <= T)`` and ``1 - F(T)``.
    auc_at_threshold : float
        :func:`area_under_cdf` up to ``T``, in [0, 1].
    mean_error_ok_px : float
        Mean error of the pairs that did not fail.
    detection_s, matching_s, total_s, fps : float
        See :func:`seconds_per_pair`.
    """

    combination: str
    method: str
    aligner: str
    width: float
    threshold_px: float
    n_pairs: int
    n_undecided: int
    n_failures: int
    mean_error_px: float
    median_error_px: float
    f_at_threshold: float
    failure_rate: float
    auc_at_threshold: float
    mean_error_ok_px: float
    detection_s: float
    matching_s: float
    total_s: float
    fps: float

    def to_dict(self) -> dict:
        """Plain JSON-friendly values: str, int, float, with NaN and infinities as ``None``."""
        out = asdict(self)
        for k, v in out.items():
            if isinstance(v, float):
                out[k] = _json_float(v)
        return out

    @classmethod
    def from_dict(cls, d: Mapping) -> "Scores":
        """Inverse of :meth:`to_dict`. ``None`` becomes NaN, except ``fps``, where it was either: a ``total_s``
        of 0 restores ``inf``. The timings (``detection_s``, ``matching_s``, ``total_s``, ``fps``) may be absent:
        ``scores.json`` keeps them in a file of its own; they are then NaN."""
        kw = {}
        for f in fields(cls):
            v = d.get(f.name) if f.name in TIMING_FIELDS else d[f.name]
            if f.type in ("float", float):
                v = math.nan if v is None else float(v)
            kw[f.name] = v
        if math.isnan(kw["fps"]) and kw["total_s"] == 0:
            kw["fps"] = math.inf
        return cls(**kw)


def score(
    estimate,
    gt,
    *,
    combination: str,
    ok=None,
    detection_s=None,
    matching_s=None,
    threshold_px: float,
    width: float | None = None,
    reference_width: float | None = None,
) -> Scores:
    """Score one combination on one dataset.

    Parameters
    ----------
    estimate, gt : array_like of float, shape (N,)
        Estimated and ground-truth shifts in pixels at ``width``.
    combination : str
        ``"<method>-<aligner>"``.
    ok : array_like of bool, shape (N,), optional
        The aligner's ``ok`` flags; ``None`` means all decided.
    detection_s, matching_s : array_like of float, shape (N,), optional
        Seconds per pair; see :func:`seconds_per_pair`.
    threshold_px : float
        Failure threshold at ``reference_width``.
    width, reference_width : float, optional
        Evaluation and reference widths in pixels; neither: ``threshold_px`` is taken unscaled.

    Returns
    -------
    Scores
        All error statistics are NaN (and counts 0) when there are no pairs.
    """
    method, aligner = split_combination(combination)
    e = absolute_errors(estimate, gt)
    kw = dict(threshold_px=threshold_px, width=width, reference_width=reference_width)
    t = scale_px(threshold_px, width, reference_width)
    n_undecided = 0 if ok is None else int(np.count_nonzero(~np.asarray(ok, dtype=bool).reshape(-1)))
    fr = failure_rate(e, **kw)
    return Scores(
        combination=combination,
        method=method,
        aligner=aligner,
        width=math.nan if width is None else float(width),  # NaN: lengths taken unscaled
        threshold_px=t,
        n_pairs=int(e.size),
        n_undecided=n_undecided,
        n_failures=int(np.count_nonzero(e > t)),
        mean_error_px=float(e.mean()) if e.size else math.nan,
        median_error_px=float(np.median(e)) if e.size else math.nan,
        f_at_threshold=1.0 - fr,
        failure_rate=fr,
        auc_at_threshold=area_under_cdf(e, **kw),
        mean_error_ok_px=mean_error_excluding_failures(e, **kw),
        **seconds_per_pair(detection_s, matching_s),
    )


def unscored(
    estimate,
    *,
    combination: str,
    ok=None,
    detection_s=None,
    matching_s=None,
    threshold_px: float,
    width: float | None = None,
    reference_width: float | None = None,
) -> Scores:
    """The :class:`Scores` of a combination whose pairs have no ground truth: the pairs aligned, the undecided
    ones and the timings; every error statistic NaN and ``n_failures`` 0 (nothing can be called a failure)."""
    method, aligner = split_combination(combination)
    a = np.asarray(estimate, dtype=float).reshape(-1)
    if not np.isfinite(a).all():
        raise ValueError("estimates must be finite (undecided aligners report 0.0, not NaN)")
    n_undecided = 0 if ok is None else int(np.count_nonzero(~np.asarray(ok, dtype=bool).reshape(-1)))
    nan = math.nan
    return Scores(combination=combination, method=method, aligner=aligner,
                  width=math.nan if width is None else float(width),
                  threshold_px=scale_px(threshold_px, width, reference_width), n_pairs=int(a.size),
                  n_undecided=n_undecided, n_failures=0, mean_error_px=nan, median_error_px=nan,
                  f_at_threshold=nan, failure_rate=nan, auc_at_threshold=nan, mean_error_ok_px=nan,
                  **seconds_per_pair(detection_s, matching_s))


def _combination_column(df: pd.DataFrame) -> pd.Series:
    if "combination" in df.columns:
        return df["combination"].astype(str)
    if {"method", "aligner"} <= set(df.columns):
        return df["method"].astype(str) + "-" + df["aligner"].astype(str)
    raise ValueError("the frame needs a 'combination' column or 'method' and 'aligner' columns")


def score_frame(
    pairs: pd.DataFrame,
    *,
    threshold_px: float,
    width: float | None = None,
    reference_width: float | None = None,
) -> dict[str, Scores]:
    """:func:`score` every combination of a long per-pair frame.

    Parameters
    ----------
    pairs : DataFrame
        One row per (combination, pair) with ``combination`` (or ``method`` and ``aligner``), ``estimate``,
        ``gt`` and optionally ``ok``, ``detection_s``, ``matching_s``.

    Returns
    -------
    dict of str to Scores
        In order of first appearance.
    """
    comb = _combination_column(pairs)
    out = {}
    for name, rows in pairs.groupby(comb, sort=False):
        opt = {c: rows[c].to_numpy() for c in ("ok", "detection_s", "matching_s") if c in rows.columns}
        out[str(name)] = score(
            rows["estimate"].to_numpy(),
            rows["gt"].to_numpy(),
            combination=str(name),
            threshold_px=threshold_px,
            width=width,
            reference_width=reference_width,
            **opt,
        )
    return out


def errors_by_combination(data) -> dict[str, np.ndarray]:
    """Normalise the inputs the statistics accept to ``{combination: errors}``.

    Parameters
    ----------
    data : mapping of str to array_like, or DataFrame
        Either ``{combination: errors}`` or a long frame with ``combination`` (or ``method`` and ``aligner``)
        and either ``error`` or ``estimate`` and ``gt`` columns.

    Returns
    -------
    dict of str to ndarray of float64
        In the mapping's order, or the frame's order of first appearance.
    """
    if isinstance(data, pd.DataFrame):
        comb = _combination_column(data)
        if "error" in data.columns:
            err = data["error"].to_numpy(dtype=float)
        else:
            err = absolute_errors(data["estimate"], data["gt"])
        s = pd.Series(err, index=data.index)
        return {str(k): _as_errors(v.to_numpy()) for k, v in s.groupby(comb, sort=False)}
    return {str(k): _as_errors(v) for k, v in data.items()}
