"""Statistics that hold: a calibrated meaningfulness test, paired tests on places, bootstrap intervals over places.

The study's tests (:mod:`landmarks.evaluate.stats`) treat the evaluation pairs as independent samples. They are not:
the queries of one place share its map image (one map image, several queries), so their errors and estimates are
correlated. Everything here takes **places as the units**: the place of a pair is the place of its *map* image
(``Rectified.records`` of ``Rectified.pairs[i].map_id``; every pair's query shows the same place).

- :func:`rank_meaningfulness_test`: one-sided test that an estimate carries positive information about the ground
  truth (Spearman's rank correlation on all pairs, place-block permutation null). Calibrated: see its docstring and
  ``tests/test_evaluate_inference.py`` / ``python -m benchmarks.calibration``.
- :func:`place_means`: per-place mean of per-pair values (the unit of the paired tests).
- :func:`wilcoxon_tests`: Wilcoxon signed-rank test of each combination against a reference on per-place mean
  errors, family corrected (Holm, statsmodels' ``multipletests``).
- :func:`friedman_test`: Friedman test across several combinations on per-place mean errors.
- :func:`place_bootstrap_weights`, :func:`bootstrap_ratio`: percentile bootstrap intervals resampling places (a
  place's pairs stay together), seeded and deterministic.

Several training seeds enter as a leading axis ``S`` of the estimates and errors: the ground truth and the places are
the same for every seed, so the statistics average over seeds per place (never treating a seed's repeat of a pair as a
new sample).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass

import numpy as np
import scipy.stats
from statsmodels.stats.multitest import multipletests

from landmarks.evaluate.errors import _json_float, json_record

# --------------------------------------------------------------------------------------------------------------
# Places


def place_codes(places, n: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(codes, labels)``: each pair's place as an index ``0..P-1`` into the sorted distinct place labels.

    ``places`` None means every pair is its own place (``n`` pairs).
    """
    if places is None:
        if n is None:
            raise ValueError("need the number of pairs when no places are given")
        return np.arange(n), np.arange(n)
    labels, codes = np.unique(np.asarray(places).reshape(-1), return_inverse=True)
    if n is not None and codes.size != n:
        raise ValueError(f"{codes.size} place labels for {n} pairs")
    return codes.astype(np.intp), labels


def place_sums(values, codes: np.ndarray, n_places: int) -> np.ndarray:
    """Sum of ``values`` (shape ``(..., N)``) over each place's pairs: shape ``(..., P)``."""
    v = np.asarray(values, dtype=float)
    onehot = np.zeros((codes.size, n_places))
    onehot[np.arange(codes.size), codes] = 1.0
    return v @ onehot


def place_means(values, places) -> np.ndarray:
    """Per-place mean of per-pair ``values`` (shape ``(N,)`` or ``(S, N)`` for ``S`` seeds), in sorted place order.

    With seeds, a place's mean runs over its pairs and every seed (equal weight per pair and seed). Returns ``(P,)``.
    """
    v = np.asarray(values, dtype=float)
    v = v.reshape(-1, v.shape[-1])
    codes, labels = place_codes(places, v.shape[-1])
    counts = np.bincount(codes, minlength=labels.size) * v.shape[0]
    return place_sums(v, codes, labels.size).sum(axis=0) / counts


def place_permutations(places, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` random permutations of the pairs that respect the places: shape ``(n, N)``, ``x[perm]`` permuted.

    Each permutation moves every place's block of pairs, as a whole, onto another place with the same number of
    pairs (places of one size are shuffled among themselves), and shuffles the pairs within each block. Under the
    null hypothesis that the estimates are independent of the ground truth, and if places are exchangeable and a
    place's pairs are exchangeable among themselves, the ground truth permuted this way has the distribution of the
    ground truth itself (with all its within-place correlation), which is what a permutation test needs.
    ``places`` None: a plain permutation of all pairs.
    """
    if places is None:
        raise ValueError("pass the places (or np.arange(N) for independent pairs)")
    codes, labels = place_codes(places)
    out = np.empty((n, codes.size), dtype=np.intp)
    members = [np.flatnonzero(codes == k) for k in range(labels.size)]
    sizes = np.array([m.size for m in members])
    for size in np.unique(sizes):
        block = np.stack([members[k] for k in np.flatnonzero(sizes == size)])  # (K, m) pair indices
        order = np.argsort(rng.random((n, block.shape[0])), axis=1)  # which block lands on slot k
        within = np.argsort(rng.random((n, block.shape[0], size)), axis=2)
        out[:, block.ravel()] = block[order[:, :, None], within].reshape(n, -1)
    return out


# --------------------------------------------------------------------------------------------------------------
# The calibrated meaningfulness test


@dataclass(frozen=True)
class RankMeaningfulness:
    """Result of :func:`rank_meaningfulness_test` for one combination (the calibrated column of Table 1).

    Attributes
    ----------
    combination : str
    n_pairs, n_places, n_seeds : int
    rho : float
        Spearman's rank correlation of estimate and ground truth over all pairs (mean over seeds).
    p_value : float
        One-sided permutation p-value, ``(1 + #{rho_perm >= rho}) / (1 + n_permutations)``.
    n_permutations : int
    alpha : float
        The level compared with (Šidák-corrected in :func:`rank_meaningfulness_tests`).
    passed : bool
        ``p_value <= alpha``.
    note : str
        Why the estimate cannot carry information (constant estimate or ground truth); ``""`` otherwise.
    """

    combination: str
    n_pairs: int
    n_places: int
    n_seeds: int
    rho: float
    p_value: float
    n_permutations: int
    alpha: float
    passed: bool
    note: str = ""

    def to_dict(self) -> dict:
        return json_record(self)


def _standardised_ranks(x: np.ndarray) -> np.ndarray:
    """Mid-ranks along the last axis, centred and scaled to unit norm (all zeros for a constant row)."""
    r = scipy.stats.rankdata(x, axis=-1)
    r = r - r.mean(axis=-1, keepdims=True)
    norm = np.sqrt((r**2).sum(axis=-1, keepdims=True))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(norm > 0, r / np.where(norm > 0, norm, 1.0), 0.0)


def rank_meaningfulness_pvalues(
    estimates, gt, *, places, n_permutations: int, seed: int, chunk: int = 4_000_000
) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised core of :func:`rank_meaningfulness_test` over ``D`` independent data sets (the simulations).

    Parameters
    ----------
    estimates : array_like, shape (N,), (S, N) or (D, S, N)
        Estimated shifts; ``S`` seeds share the ground truth.
    gt : array_like, shape (N,) or (D, N)
    places : array_like, shape (N,)
        Place label of each pair (shared by all data sets); ``np.arange(N)`` for independent pairs.
    n_permutations : int
    seed : int
        Seeds the permutations: the same inputs give the same p-values. Each data set gets its own permutations.
    chunk : int
        Work size bound (data sets x permutations x pairs) per step.

    Returns
    -------
    rho, p : ndarray, shape (D,)
    """
    a = np.asarray(estimates, dtype=float)
    a = a.reshape((1,) * (3 - a.ndim) + a.shape) if a.ndim < 3 else a
    d, _, n = a.shape
    g = np.broadcast_to(np.asarray(gt, dtype=float).reshape(-1, n), (d, n))
    if n_permutations < 1:
        raise ValueError(f"need at least one permutation, got {n_permutations}")
    za, zg = _standardised_ranks(a), _standardised_ranks(g)
    rho = np.einsum("dsn,dn->d", za, zg) / a.shape[1]
    rng = np.random.default_rng(seed)
    exceed = np.zeros(d)
    step = max(1, chunk // (n_permutations * n))
    tol = 1e-12  # rho computed two ways (identity permutation) may differ in the last bits
    for lo in range(0, d, step):
        hi = min(d, lo + step)
        perms = place_permutations(places, (hi - lo) * n_permutations, rng).reshape(hi - lo, n_permutations, n)
        zg_perm = np.take_along_axis(zg[lo:hi, None, :], perms, axis=-1)
        null = np.einsum("dsn,dbn->db", za[lo:hi], zg_perm) / a.shape[1]
        exceed[lo:hi] = (null >= rho[lo:hi, None] - tol).sum(axis=1)
    return rho, (1.0 + exceed) / (1.0 + n_permutations)


def rank_meaningfulness_test(
    estimate,
    gt,
    *,
    places,
    alpha: float,
    n_permutations: int,
    seed: int,
    combination: str = "",
) -> RankMeaningfulness:
    """Does the estimate carry positive information about the ground truth? One-sided, calibrated.

    The statistic is Spearman's rank correlation ``rho`` between estimate and ground truth on **all** pairs (with
    several seeds, the mean of the seeds' ``rho``); the p-value is the share of place-block permutations of the
    ground truth (:func:`place_permutations`) whose ``rho`` reaches the observed one. The null hypothesis is "the
    estimate is independent of the ground truth"; the alternative is a positive association.

    Why this test and not the study's (:func:`landmarks.evaluate.stats.meaningfulness_test`):

    - *No selection on the outcome.* The study removes pairs with ``|a - g| > T`` before regressing ``a`` on ``g``.
      For an estimate unrelated to ``g`` the pairs kept are exactly those where ``a`` happens to lie near ``g``, so
      the kept pairs show a slope near 1 built out of nothing (a uniform guess passes almost always). Ranks on all
      pairs need no such removal: a failure moves a rank, never more, so failures cannot dominate the statistic the
      way they dominate a least-squares fit.
    - *One-sided.* Only a positive association means the estimate follows the ground truth; a significantly
      negative slope passes the study's two-sided F-test.
    - *Exact under dependence between pairs.* The queries of a place share its map image, so neither the estimates
      nor the ground truths of a place are independent; textbook p-values (the F-test, Spearman's t approximation)
      assume they are, and are too small when both sides cluster. The permutation null moves whole places (and
      shuffles within them), which preserves that structure: the test is exact (``P(p <= alpha) <= alpha``) whenever
      places are exchangeable and so are the pairs within a place, whatever the failures, ties (undecided pairs
      report 0) or distribution of the errors. The Monte Carlo p-value ``(1 + k) / (1 + B)`` keeps it exact for any
      number of permutations ``B``; ``B`` only limits the smallest p-value (``1 / (1 + B)``, which must lie below the
      Šidák level) and the power.

    Parameters
    ----------
    estimate : array_like, shape (N,) or (S, N)
        Estimated shifts (pixels), one row per seed.
    gt : array_like, shape (N,)
    places : array_like, shape (N,)
        The place of each pair (its map image's place).
    alpha : float
        The level the p-value is compared with.
    n_permutations : int
    seed : int
        Seeds the permutations (deterministic).
    combination : str

    Returns
    -------
    RankMeaningfulness
        A constant estimate (every seed) or a constant ground truth gives ``rho = 0``, ``p = 1`` and a note.
    """
    a = np.asarray(estimate, dtype=float)
    a = a.reshape(-1, a.shape[-1])
    g = np.asarray(gt, dtype=float).reshape(-1)
    if a.shape[-1] != g.size:
        raise ValueError(f"estimate has {a.shape[-1]} pairs but gt has {g.size}")
    places = np.arange(g.size) if places is None else np.asarray(places).reshape(-1)
    n_places = int(np.unique(places).size) if g.size else 0
    base = dict(combination=combination, n_pairs=int(g.size), n_places=n_places, n_seeds=int(a.shape[0]),
                n_permutations=int(n_permutations), alpha=float(alpha))
    note = ""
    if g.size < 2 or np.ptp(g) == 0:
        note = "constant ground truth: no association to test"
    elif all(np.ptp(row) == 0 for row in a):
        note = "constant estimate: it does not follow the ground truth"
    if note:
        return RankMeaningfulness(**base, rho=0.0, p_value=1.0, passed=False, note=note)
    rho, p = rank_meaningfulness_pvalues(a, g, places=places, n_permutations=n_permutations, seed=seed)
    return RankMeaningfulness(**base, rho=float(rho[0]), p_value=float(p[0]), passed=bool(p[0] <= alpha))


def rank_meaningfulness_tests(
    data: Mapping[str, tuple],
    *,
    places,
    alpha: float,
    n_permutations: int,
    seed: int,
    include: Iterable[str] | None = None,
) -> dict[str, RankMeaningfulness]:
    """:func:`rank_meaningfulness_test` for each combination at the Šidák level of the family.

    ``data`` maps a combination to ``(estimate, gt)``; ``n`` of the Šidák level is the number of combinations
    tested (``include``, default all). Every combination uses the same seed (common random permutations).
    """
    from landmarks.evaluate.stats import sidak_level

    names = list(data) if include is None else list(include)
    if not names:
        return {}
    level = sidak_level(alpha, len(names))
    return {n: rank_meaningfulness_test(*data[n], places=places, alpha=level, n_permutations=n_permutations,
                                        seed=seed, combination=n) for n in names}


# --------------------------------------------------------------------------------------------------------------
# Paired tests on places


@dataclass(frozen=True)
class PairedTest:
    """Wilcoxon signed-rank test of one combination against a reference on per-place mean errors.

    Attributes
    ----------
    combination, reference : str
    n_places : int
        Places compared (pairs of places with equal means are dropped by the test, as ``zero_method='wilcox'``).
    mean_difference_px : float
        Mean over places of ``combination - reference`` place mean errors (negative: the combination is better).
    statistic : float
        scipy's Wilcoxon statistic; NaN when undefined.
    p_value, p_adjusted : float
        Raw p-value and the family-corrected one (Holm over the tests of one call).
    alternative : str
        ``"two-sided"`` or ``"less"`` (the combination's errors are smaller).
    alpha : float
    significant : bool
        ``p_adjusted <= alpha``.
    note : str
    """

    combination: str
    reference: str
    n_places: int
    mean_difference_px: float
    statistic: float
    p_value: float
    p_adjusted: float
    alternative: str
    alpha: float
    significant: bool
    note: str = ""

    def to_dict(self) -> dict:
        return json_record(self)


def wilcoxon_tests(
    place_errors: Mapping[str, np.ndarray],
    reference: str,
    *,
    alpha: float,
    alternative: str,
    include: Iterable[str] | None = None,
    correction: str = "holm",
) -> dict[str, PairedTest]:
    """Wilcoxon signed-rank test (``scipy.stats.wilcoxon``) of each combination against ``reference``.

    Parameters
    ----------
    place_errors : mapping of str to ndarray, shape (P,)
        Per-place mean absolute errors (:func:`place_means`), the same places in the same order for every entry.
    reference : str
        The combination compared against (SIFT, or the constant no-information estimate).
    alpha : float
        Family-wise level.
    alternative : {"two-sided", "less"}
        ``"less"``: the combination's place errors are smaller than the reference's.
    include : iterable of str, optional
        The combinations to test (default every one but the reference).
    correction : str
        ``multipletests`` method for the family (default Holm).

    Returns
    -------
    dict of str to PairedTest
        A combination whose place errors equal the reference's everywhere gets ``p = 1`` and a note.
    """
    ref = np.asarray(place_errors[reference], dtype=float)
    names = [n for n in (place_errors if include is None else include) if n != reference]
    raw = {}
    for n in names:
        x = np.asarray(place_errors[n], dtype=float)
        if x.shape != ref.shape:
            raise ValueError(f"{n} has {x.size} places, {reference} {ref.size}")
        d = x - ref
        nonzero = int(np.count_nonzero(d))
        if nonzero == 0:
            raw[n] = (math.nan, 1.0, 0, float(d.mean()) if d.size else math.nan,
                      f"equal to {reference} on every place")
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = scipy.stats.wilcoxon(x, ref, alternative=alternative, zero_method="wilcox")
        raw[n] = (float(res.statistic), float(res.pvalue), nonzero, float(d.mean()), "")
    if not raw:
        return {}
    p = np.array([v[1] for v in raw.values()])
    _, p_adj, _, _ = multipletests(p, alpha=alpha, method=correction)
    return {
        n: PairedTest(n, reference, k, diff, stat, pv, float(pa), alternative, float(alpha), bool(pa <= alpha), note)
        for (n, (stat, pv, k, diff, note)), pa in zip(raw.items(), p_adj)
    }


@dataclass(frozen=True)
class FriedmanTest:
    """Friedman test across combinations on per-place mean errors (places are the blocks)."""

    groups: tuple[str, ...]
    n_places: int
    statistic: float
    p_value: float
    alpha: float
    significant: bool
    note: str = ""

    def to_dict(self) -> dict:
        d = json_record(self)
        d["groups"] = list(self.groups)
        return d


def friedman_test(place_errors: Mapping[str, np.ndarray], *, alpha: float,
                  include: Iterable[str] | None = None) -> FriedmanTest:
    """``scipy.stats.friedmanchisquare`` across the combinations, each a vector of per-place mean errors.

    With fewer than three groups the test is not run (``note`` says so; two groups: see the Wilcoxon tests).
    """
    names = list(place_errors if include is None else include)
    samples = [np.asarray(place_errors[n], dtype=float) for n in names]
    n_places = int(samples[0].size) if samples else 0
    nan = math.nan
    if len(names) < 3:
        return FriedmanTest(tuple(names), n_places, nan, nan, float(alpha), False,
                            f"{len(names)} group(s): the Friedman test needs at least 3 (see the paired tests)")
    if np.ptp(np.stack(samples), axis=0).max() == 0:
        return FriedmanTest(tuple(names), n_places, nan, nan, float(alpha), False,
                            "the groups are equal on every place")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        q, p = scipy.stats.friedmanchisquare(*samples)
    return FriedmanTest(tuple(names), n_places, float(q), float(p), float(alpha), bool(p <= alpha))


# --------------------------------------------------------------------------------------------------------------
# Bootstrap over places


@dataclass(frozen=True)
class Interval:
    """A point estimate and its percentile bootstrap interval at ``level``."""

    estimate: float
    low: float
    high: float
    level: float

    def to_dict(self) -> dict:
        return {k: _json_float(v) for k, v in asdict(self).items()}


def place_bootstrap_weights(n_places: int, *, n_resamples: int, seed: int) -> np.ndarray:
    """How often each place is drawn in each of ``n_resamples`` resamples of ``n_places`` places with replacement.

    Shape ``(n_resamples, n_places)``, integer counts summing to ``n_places`` per row; seeded (deterministic).
    Every statistic of one report uses the same resamples.
    """
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, n_places, size=(n_resamples, n_places))
    w = np.zeros((n_resamples, n_places))
    np.add.at(w, (np.repeat(np.arange(n_resamples), n_places), draws.ravel()), 1.0)
    return w


def bootstrap_ratio(numerator, denominator, weights: np.ndarray, *, level: float) -> tuple[np.ndarray, ...]:
    """Percentile bootstrap of ``sum_p num_p / sum_p den_p`` over resampled places.

    Parameters
    ----------
    numerator : array_like, shape (P,) or (P, K)
        Per-place sums (e.g. of errors over the place's pairs and seeds; ``K`` statistics at once, e.g. a CDF grid).
    denominator : array_like, shape (P,)
        Per-place counts (pairs x seeds).
    weights : ndarray, shape (B, P)
        :func:`place_bootstrap_weights`.
    level : float
        Coverage of the interval, e.g. 0.95.

    Returns
    -------
    estimate, low, high : ndarray, shape () or (K,)
        The statistic on the data and the ``(1 - level) / 2`` and ``(1 + level) / 2`` quantiles of its resamples.
    """
    num = np.asarray(numerator, dtype=float)
    den = np.asarray(denominator, dtype=float)
    est = num.sum(axis=0) / den.sum()
    boot = (weights @ num) / (weights @ den)[:, None] if num.ndim == 2 else (weights @ num) / (weights @ den)
    low, high = np.quantile(boot, [(1 - level) / 2, (1 + level) / 2], axis=0)
    return est, low, high


def bootstrap_mean(values, places, weights: np.ndarray, *, level: float) -> Interval:
    """Bootstrap interval of the mean of per-pair ``values`` (shape ``(N,)`` or ``(S, N)``), resampling places.

    ``weights`` come from :func:`place_bootstrap_weights` with the number of distinct places.
    """
    v = np.asarray(values, dtype=float)
    v = v.reshape(-1, v.shape[-1])
    codes, labels = place_codes(places, v.shape[-1])
    sums = place_sums(v, codes, labels.size).sum(axis=0)
    counts = np.bincount(codes, minlength=labels.size) * v.shape[0]
    est, low, high = bootstrap_ratio(sums, counts, weights, level=level)
    return Interval(float(est), float(low), float(high), float(level))


def bootstrap_cdf_band(errors, places, t: np.ndarray, weights: np.ndarray, *, level: float):
    """Pointwise bootstrap band of the empirical CDF ``F(t)`` (resampling places); returns ``(F, low, high)``."""
    e = np.asarray(errors, dtype=float)
    e = e.reshape(-1, e.shape[-1])
    codes, labels = place_codes(places, e.shape[-1])
    below = (e[:, :, None] <= np.asarray(t, dtype=float)[None, None, :]).sum(axis=0)  # (N, T)
    onehot = np.zeros((labels.size, codes.size))
    onehot[codes, np.arange(codes.size)] = 1.0
    counts = np.bincount(codes, minlength=labels.size) * e.shape[0]
    return bootstrap_ratio(onehot @ below, counts, weights, level=level)
