"""Representatives, meaningfulness (OLS + Šidák) and Kruskal-Wallis against independent computations."""

import math

import numpy as np
import pandas as pd
import pytest
import scipy.stats
from statsmodels.stats.multitest import multipletests

from landmarks.evaluate.stats import (
    difference_test,
    meaningfulness_test,
    meaningfulness_tests,
    rank_aligners,
    select_representatives,
    sidak_level,
)

# --------------------------------------------------------------------------------------------------------------
# Šidák


@pytest.mark.parametrize("n, expected", [(1, 0.05), (5, 0.0102062183), (29, 0.0017671710)])
def test_sidak_level_closed_form_and_statsmodels(n, expected):
    level = sidak_level(0.05, n)
    assert level == pytest.approx(expected, rel=1e-8)
    assert level == pytest.approx(1 - 0.95 ** (1 / n), rel=1e-12)
    assert (1 - level) ** n == pytest.approx(0.95, rel=1e-12)  # the family-wise level is exactly alpha
    _, _, alpha_sidak, _ = multipletests(np.full(n, 0.5), alpha=0.05, method="sidak")
    assert level == pytest.approx(alpha_sidak, rel=1e-12)


def test_sidak_level_rejects_bad_arguments():
    with pytest.raises(ValueError):
        sidak_level(0.05, 0)
    with pytest.raises(ValueError):
        sidak_level(1.5, 3)


# --------------------------------------------------------------------------------------------------------------
# Meaningfulness

G = np.linspace(-60.0, 60.0, 13)


def test_exact_line_with_planted_outlier_removed():
    a = 2 * G + 1
    a[4] = G[4] + 200  # error 200 px > 70: a failure, must not enter the fit
    r = meaningfulness_test(a, G, threshold_px=70.0)
    assert (r.n_pairs, r.n_used) == (13, 12)
    assert r.slope == pytest.approx(2.0) and r.intercept == pytest.approx(1.0)
    assert r.r_squared == pytest.approx(1.0) and r.passed and r.note == ""
    # Kept in (threshold beyond the outlier), it would pull the fit away from the line.
    kept = meaningfulness_test(a, G, threshold_px=1000)
    assert kept.n_used == 13 and abs(kept.slope - 2) > 0.1


def test_noisy_fit_matches_linregress():
    rng = np.random.default_rng(0)
    a = 0.8 * G + 3 + rng.normal(0, 5, G.size)
    r = meaningfulness_test(a, G, alpha=0.01, threshold_px=70.0)
    ref = scipy.stats.linregress(G, a)
    assert r.slope == pytest.approx(ref.slope) and r.intercept == pytest.approx(ref.intercept)
    assert r.r_squared == pytest.approx(ref.rvalue**2)
    assert r.f_value == pytest.approx((ref.slope / ref.stderr) ** 2)  # F = t^2 with one regressor
    assert r.p_value == pytest.approx(ref.pvalue)
    assert r.passed == (ref.pvalue <= 0.01)


def test_unrelated_estimate_fails():
    a = np.array([1.0, -1.0] * 6 + [1.0])  # no trend in g
    r = meaningfulness_test(a, G, threshold_px=70.0)
    assert r.p_value > 0.5 and not r.passed


@pytest.mark.parametrize(
    "a, g, note",
    [
        ([1.0, 2.0], [1.0, 2.0], "only 2 pairs"),
        ([], [], "only 0 pairs"),
        ([1.0, 2.0, 300.0, 3.0], [1.0, 2.0, 3.0, 200.0], "only 2 pairs"),  # two failures removed
        ([1.0, 2.0, 3.0], [5.0, 5.0, 5.0], "constant ground truth"),
        (np.zeros(13), G, "constant estimate"),
    ],
)
def test_degenerate_inputs_fail_without_raising(a, g, note):
    r = meaningfulness_test(a, g, threshold_px=70.0)
    assert not r.passed and note in r.note
    assert math.isnan(r.p_value) and math.isnan(r.f_value) and math.isnan(r.r_squared)
    assert r.to_dict()["p_value"] is None


def test_meaningfulness_tests_use_sidak_and_count_undefined_tests():
    rng = np.random.default_rng(1)
    good = 2 * G + rng.normal(0, 2, G.size)
    data = {"m-a": (good, G), "n-b": (np.zeros(13), G), "none-sift": (G + rng.normal(0, 3, G.size), G)}
    res = meaningfulness_tests(data, alpha=0.05, threshold_px=70.0)
    assert list(res) == ["m-a", "n-b", "none-sift"]
    assert all(r.alpha == pytest.approx(1 - 0.95 ** (1 / 3)) for r in res.values())
    assert res["m-a"].passed and res["none-sift"].passed and not res["n-b"].passed
    sub = meaningfulness_tests(data, include=["m-a"], threshold_px=70.0)
    assert list(sub) == ["m-a"] and sub["m-a"].alpha == pytest.approx(0.05)
    df = pd.DataFrame({"combination": ["m-a"] * 13, "estimate": good, "gt": G})
    assert meaningfulness_tests(df, threshold_px=70.0)["m-a"].slope == pytest.approx(res["m-a"].slope)
    assert meaningfulness_tests({}, threshold_px=70.0) == {}
    with pytest.raises(KeyError):
        meaningfulness_tests(data, include=["x-y"], threshold_px=70.0)


# --------------------------------------------------------------------------------------------------------------
# Kruskal-Wallis


def _h_by_rank_formula(*groups):
    """H = 12 / (N (N + 1)) * sum(R_j^2 / n_j) - 3 (N + 1), over the tie correction 1 - sum(t^3 - t) / (N^3 - N)."""
    pooled = np.concatenate(groups)
    n = pooled.size
    ranks = scipy.stats.rankdata(pooled)  # mid-ranks; with no ties simply 1..N in sorted order
    h, start = 0.0, 0
    for g in groups:
        r = ranks[start : start + len(g)].sum()
        h += r**2 / len(g)
        start += len(g)
    h = 12 / (n * (n + 1)) * h - 3 * (n + 1)
    _, counts = np.unique(pooled, return_counts=True)
    return h / (1 - np.sum(counts**3 - counts) / (n**3 - n))


def test_kruskal_no_ties_textbook():
    # Ten distinct values; their ranks are 1..10 in order, giving rank sums 12, 25 and 18.
    a, b, c = [0.5, 4.1, 7.3], [1.2, 4.9, 8.0, 9.6], [2.2, 6.0, 8.8]
    # H = 12 / 110 * (12^2/3 + 25^2/4 + 18^2/3) - 33 = 12 * 312.25 / 110 - 33
    expected = 12 * 312.25 / 110 - 33
    assert _h_by_rank_formula(np.array(a), np.array(b), np.array(c)) == pytest.approx(expected)
    r = difference_test({"m-a": a, "n-b": b, "none-sift": c})
    assert r.h == pytest.approx(expected)
    assert r.p_value == pytest.approx(scipy.stats.chi2.sf(expected, df=2))
    assert not r.significant and r.groups == ("m-a", "n-b", "none-sift")


def test_kruskal_with_ties_matches_rank_formula():
    a, b = np.array([1.0, 2.0, 2.0, 3.0]), np.array([2.0, 4.0, 5.0, 5.0, 6.0])
    r = difference_test({"m-a": a, "n-b": b})
    assert r.h == pytest.approx(_h_by_rank_formula(a, b))


def test_kruskal_include_and_undefined_cases():
    errs = {"m-a": [1.0, 2.0, 3.0], "n-b": [10.0, 11.0, 12.0], "o-c": [1.5, 2.5]}
    r = difference_test(errs, include=["m-a", "n-b"])
    assert r.groups == ("m-a", "n-b")
    assert r.h == pytest.approx(_h_by_rank_formula(np.r_[1.0, 2, 3], np.r_[10.0, 11, 12]))
    for include, note in [(["m-a"], "at least 2"), ([], "at least 2")]:
        r = difference_test(errs, include=include)
        assert math.isnan(r.h) and math.isnan(r.p_value) and not r.significant and note in r.note
    r = difference_test({"m-a": [2.0, 2.0], "n-b": [2.0]})
    assert math.isnan(r.h) and "identical" in r.note
    r = difference_test({"m-a": [], "n-b": [2.0]})
    assert math.isnan(r.h) and "no errors" in r.note
    assert r.to_dict()["h"] is None and r.to_dict()["groups"] == ["m-a", "n-b"]


# --------------------------------------------------------------------------------------------------------------
# Representatives

# Threshold T = 70. Method m: "b" and "a" tie on F(T) = 2/3; "a" has the smaller clipped mean error
# (0 + 50 + 70) / 3 = 40 against (30 + 30 + 70) / 3 = 43.3, so it wins although "b" is listed first.
# "c" has the smallest clipped mean, (1 + 1 + 70 + 70) / 4 = 35.5, but a lower F(T) = 1/2.
TIE = {
    "m-b": [30.0, 30.0, 100.0],
    "m-a": [0.0, 50.0, 100.0],
    "m-c": [1.0, 1.0, 100.0, 100.0],
    "none-template": [0.0, 0.0, 0.0],
    "none-sift": [60.0, 80.0, 90.0],
}


def test_tie_on_f_is_broken_by_clipped_mean_and_baseline_is_always_in():
    ranked = rank_aligners(TIE, threshold_px=70.0).set_index("combination")
    assert ranked.loc[["m-a", "m-b", "m-c"], "rank"].tolist() == [1, 2, 3]
    assert ranked.loc["m-a", "clipped_mean_error_px"] == pytest.approx(40.0)
    # none-template beats the baseline on F, yet the baseline stays a representative.
    assert select_representatives(TIE, threshold_px=70.0) == ["m-a", "none-template", "none-sift"]


def test_tolerance_widens_the_tie():
    # With tolerance 0.2, "c" (F = 0.5, within 1/6 of 2/3) joins the tie and wins on clipped mean error.
    assert select_representatives(TIE, tolerance=0.2, threshold_px=70.0)[0] == "m-c"


def test_representatives_from_a_long_frame_and_without_baseline():
    df = pd.DataFrame(
        [("m", al, e) for al, es in [("b", TIE["m-b"]), ("a", TIE["m-a"])] for e in es],
        columns=["method", "aligner", "error"],
    )
    assert select_representatives(df, threshold_px=70.0) == ["m-a"]  # no baseline in the data: nothing to add
    assert select_representatives(TIE, baseline=None, threshold_px=70.0) == ["m-a", "none-template"]


def test_threshold_is_scaled_to_the_width():
    errs = {"m-a": [100.0, 100.0], "m-b": [0.0, 200.0]}
    assert select_representatives(errs, threshold_px=70.0) == ["m-b"]  # T = 70: F = 0 vs 1/2
    assert select_representatives(errs, threshold_px=70.0, width=640, reference_width=320) == ["m-a"]  # T = 140: F = 1 vs 1/2


def test_combination_without_errors_is_never_chosen():
    ranked = rank_aligners({"m-a": [], "m-b": [5.0]}, threshold_px=70.0)
    assert ranked["representative"].tolist() == [False, True] and math.isnan(ranked["rank"].iloc[0])
