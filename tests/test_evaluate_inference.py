"""The calibrated meaningfulness test, the paired tests on places and the bootstrap over places: against independent
computations on small fixed data, and calibration simulations (the pass rate of a test on data where its null
hypothesis holds must stay at its level)."""

import itertools
import math

import numpy as np
import pytest
import scipy.stats

from landmarks.evaluate.inference import (
    bootstrap_cdf_band,
    bootstrap_mean,
    friedman_test,
    place_bootstrap_weights,
    place_means,
    place_permutations,
    rank_meaningfulness_pvalues,
    rank_meaningfulness_test,
    rank_meaningfulness_tests,
    wilcoxon_tests,
)
from landmarks.evaluate.stats import meaningfulness_test, sidak_level

# --------------------------------------------------------------------------------------------------------------
# Calibration: the simulation. 180 pairs from 60 places (3 queries each), gt ~ N(0, 23 px).

N_PLACES, PER_PLACE, GT_SD = 60, 3, 23.0
N = N_PLACES * PER_PLACE
PLACES = np.repeat(np.arange(N_PLACES), PER_PLACE)
DRAWS = 1000  # per case; >= 500 as the issue asks, 1000 so that 2 x alpha at the Šidák level is 10 sd of noise away
PERMUTATIONS = 199  # the smallest p-value, 1/200, lies below the Šidák level of five tests (0.0102)
FAMILY, SIDAK = 0.05, sidak_level(0.05, 5)


def _null_case(name: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``(estimates, gt)`` of shape (DRAWS, N), estimates independent of the ground truth."""
    gt = rng.normal(0, GT_SD, (DRAWS, N))
    if name == "uniform":
        return rng.uniform(-160, 160, (DRAWS, N)), gt
    if name == "clustered":
        # both sides share a component per place (the map image): independent of each other, correlated within places
        gt = np.repeat(rng.normal(0, 19, (DRAWS, N_PLACES)), PER_PLACE, axis=1) + rng.normal(0, 13, (DRAWS, N))
        est = np.repeat(rng.normal(0, 30, (DRAWS, N_PLACES)), PER_PLACE, axis=1) + rng.normal(0, 10, (DRAWS, N))
        return est, gt
    return rng.normal(0, float(name), (DRAWS, N)), gt


@pytest.mark.slow  # seconds each on 2 cores: CI, not the fast lane
@pytest.mark.parametrize("case, seed", [("25", 25), ("40", 40), ("100", 100), ("uniform", 7), ("clustered", 11)])
def test_calibrated_test_holds_its_level_on_estimates_independent_of_the_ground_truth(case, seed):
    rng = np.random.default_rng(seed)
    est, gt = _null_case(case, rng)
    _, p = rank_meaningfulness_pvalues(est[:, None, :], gt, places=PLACES, n_permutations=PERMUTATIONS, seed=1)
    assert p.shape == (DRAWS,) and ((p > 0) & (p <= 1)).all()
    assert np.mean(p <= FAMILY) <= 2 * FAMILY
    assert np.mean(p <= SIDAK) <= 2 * SIDAK
    # and it is not vacuous: the p-values of a valid test are roughly uniform, so some draws do pass at 0.05
    assert np.mean(p <= FAMILY) >= FAMILY / 3


def test_calibrated_test_finds_an_informative_estimate():
    rng = np.random.default_rng(3)
    gt = rng.normal(0, GT_SD, (DRAWS, N))
    est = gt + rng.normal(0, 10, (DRAWS, N))
    failed = rng.random((DRAWS, N)) < 0.10
    est[failed] = rng.uniform(-160, 160, failed.sum())
    rho, p = rank_meaningfulness_pvalues(est[:, None, :], gt, places=PLACES, n_permutations=PERMUTATIONS, seed=2)
    assert np.mean(p <= SIDAK) >= 0.95 and np.mean(p <= FAMILY) >= 0.95
    assert np.median(rho) > 0.5


def test_the_studys_test_is_not_calibrated():
    """What the issue measured: failures removed before the regression build a slope out of nothing."""
    rng = np.random.default_rng(5)
    passed = [meaningfulness_test(rng.uniform(-160, 160, N), rng.normal(0, GT_SD, N), alpha=SIDAK, threshold_px=70.0).passed
              for _ in range(100)]
    assert np.mean(passed) > 10 * 2 * SIDAK


def test_a_negative_association_does_not_pass():
    rng = np.random.default_rng(8)
    g = rng.normal(0, GT_SD, N)
    r = rank_meaningfulness_test(-g + rng.normal(0, 5, N), g, places=PLACES, alpha=0.05, n_permutations=199, seed=0)
    assert r.rho < -0.9 and r.p_value == 1.0 and not r.passed


# --------------------------------------------------------------------------------------------------------------
# The calibrated test on small fixed data


def test_rank_test_statistic_is_spearman_and_p_value_is_exact_on_a_tiny_case():
    # 4 independent pairs: the permutation distribution of rho is the 24 orderings; a perfectly increasing estimate
    # is reached only by the identity, so with every permutation enumerated p would be 1/24; sampled, p estimates it.
    g = np.array([-3.0, 1.0, 2.0, 10.0])
    a = np.array([-1.0, 0.0, 5.0, 7.0])
    r = rank_meaningfulness_test(a, g, places=np.arange(4), alpha=0.05, n_permutations=20000, seed=0)
    assert r.rho == pytest.approx(scipy.stats.spearmanr(a, g).statistic) == pytest.approx(1.0)
    assert r.p_value == pytest.approx(1 / 24, abs=0.006)
    # ties (undecided pairs report 0) use mid-ranks, as Spearman's rho does
    a2 = np.array([0.0, 0.0, 5.0, 7.0])
    assert rank_meaningfulness_test(a2, g, places=np.arange(4), alpha=0.05, n_permutations=10, seed=0).rho == \
        pytest.approx(scipy.stats.spearmanr(a2, g).statistic)


def test_rank_test_degenerate_inputs_and_seeds():
    g = np.linspace(-50, 50, 12)
    places = np.repeat(np.arange(4), 3)
    const = rank_meaningfulness_test(np.zeros(12), g, places=places, alpha=0.05, n_permutations=99, seed=0)
    assert not const.passed and const.p_value == 1.0 and "constant estimate" in const.note
    flat = rank_meaningfulness_test(g, np.ones(12), places=places, alpha=0.05, n_permutations=99, seed=0)
    assert not flat.passed and "constant ground truth" in flat.note
    # two seeds: rho is the mean of the seeds' rho; the result is deterministic
    a = np.stack([g + np.sin(g), g[::-1]])
    r = rank_meaningfulness_test(a, g, places=places, alpha=0.05, n_permutations=99, seed=4)
    assert r.n_seeds == 2 and r.rho == pytest.approx(0.0)
    again = rank_meaningfulness_test(a, g, places=places, alpha=0.05, n_permutations=99, seed=4)
    assert again == r
    res = rank_meaningfulness_tests({"m-a": (g, g), "m-b": (np.zeros(12), g)}, places=places, alpha=0.05,
                                    n_permutations=99, seed=0)
    assert all(t.alpha == pytest.approx(sidak_level(0.05, 2)) for t in res.values())
    assert res["m-a"].passed and not res["m-b"].passed


def test_place_permutations_move_whole_places_onto_places_of_the_same_size():
    places = np.array([0, 0, 0, 1, 1, 1, 2, 2, 3, 3, 4])
    perms = place_permutations(places, 500, np.random.default_rng(0))
    for perm in perms:
        assert sorted(perm) == list(range(places.size))
        for p in np.unique(places):
            source = places[perm[places == p]]
            assert np.unique(source).size == 1  # the block comes from one place
            assert (places == source[0]).sum() == (places == p).sum()
    # every place of size 3 reaches every slot of size 3 (between-place shuffling happens), and within-place too
    assert {tuple(places[perm[:3]]) for perm in perms} == {(0, 0, 0), (1, 1, 1)}
    assert len({tuple(perm[:3]) for perm in perms}) == 12  # 2 source places x 3! orders


# --------------------------------------------------------------------------------------------------------------
# Paired tests


def test_place_means_average_pairs_and_seeds():
    v = np.array([[1.0, 3.0, 10.0], [3.0, 5.0, 20.0]])
    np.testing.assert_allclose(place_means(v, ["b", "b", "a"]), [15.0, 3.0])  # sorted labels: a, b


def test_friedman_known_statistic():
    # 4 places x 3 combinations, no ties within a place. Within-place ranks: (1,2,3), (2,3,1), (1,3,2), (1,2,3)
    # -> rank sums 5, 10, 9; Q = 12 / (n k (k + 1)) * sum R^2 - 3 n (k + 1) = 0.25 * 206 - 48 = 3.5,
    # and with k - 1 = 2 degrees of freedom p = exp(-Q / 2).
    pe = {"m-a": np.array([1.0, 2.0, 1.0, 1.0]), "m-b": np.array([2.0, 3.0, 3.0, 2.0]),
          "none-sift": np.array([3.0, 1.0, 2.0, 3.0])}
    r = friedman_test(pe, alpha=0.05)
    assert r.statistic == pytest.approx(3.5) and r.p_value == pytest.approx(math.exp(-1.75))
    assert not r.significant and r.n_places == 4
    two = friedman_test(pe, alpha=0.05, include=["m-a", "none-sift"])
    assert math.isnan(two.p_value) and "at least 3" in two.note and not two.significant


def _exact_signed_rank_p(d: np.ndarray, alternative: str) -> float:
    """Enumerate all 2^n sign assignments of |d| (no zeros, no ties) to get the exact p-value of W+."""
    ranks = scipy.stats.rankdata(np.abs(d))
    w_plus = ranks[d > 0].sum()
    dist = np.array([sum(r for r, s in zip(ranks, signs) if s) for signs in itertools.product([0, 1], repeat=d.size)])
    if alternative == "less":
        return float(np.mean(dist <= w_plus))
    return float(min(1.0, 2 * min(np.mean(dist <= w_plus), np.mean(dist >= w_plus))))


def test_wilcoxon_example_against_enumeration_and_holm():
    ref = np.zeros(6)
    d1 = np.array([1.0, 2.0, -3.0, 4.0, 5.0, 6.0])  # W+ = 18, W- = 3
    d2 = np.array([-1.0, -2.0, -3.0, -4.0, -5.0, 6.5])  # W+ = 6
    pe = {"none-sift": ref, "m-a": d1, "m-b": d2, "m-c": np.zeros(6)}
    res = wilcoxon_tests(pe, "none-sift", alpha=0.05, alternative="two-sided")
    assert list(res) == ["m-a", "m-b", "m-c"]
    assert res["m-a"].p_value == pytest.approx(_exact_signed_rank_p(d1, "two-sided")) == pytest.approx(10 / 64)
    assert res["m-b"].p_value == pytest.approx(_exact_signed_rank_p(d2, "two-sided"))
    assert res["m-a"].statistic == 3.0 and res["m-a"].mean_difference_px == pytest.approx(d1.mean())
    assert res["m-c"].p_value == 1.0 and "equal" in res["m-c"].note
    # Holm over the three: sorted p (p_b, p_a, 1) times (3, 2, 1), made monotone
    p_sorted = sorted([res["m-a"].p_value, res["m-b"].p_value])
    holm = [min(1, 3 * p_sorted[0]), min(1, max(3 * p_sorted[0], 2 * p_sorted[1]))]
    assert sorted([res["m-a"].p_adjusted, res["m-b"].p_adjusted]) == pytest.approx(holm)
    less = wilcoxon_tests(pe, "none-sift", alpha=0.05, alternative="less", include=["m-b"])
    assert less["m-b"].p_value == pytest.approx(_exact_signed_rank_p(d2, "less")) == pytest.approx(14 / 64)


def test_paired_tests_hold_their_level():
    """Calibration: 60 places, exchangeable errors of two combinations (the null of both tests)."""
    rng = np.random.default_rng(12)
    draws, places = 1000, 60
    common = rng.gamma(2.0, 8.0, (draws, places))  # a place's difficulty, shared by every combination
    a, b, c = (common + rng.gamma(2.0, 3.0, (draws, places)) for _ in range(3))
    p_w = scipy.stats.wilcoxon(a, b, axis=1).pvalue
    p_f = scipy.stats.friedmanchisquare(a, b, c, axis=1).pvalue
    one = wilcoxon_tests({"x-a": a[0], "none-sift": b[0]}, "none-sift", alpha=0.05, alternative="two-sided")
    assert one["x-a"].p_value == pytest.approx(p_w[0])
    assert friedman_test({"x-a": a[0], "x-b": b[0], "x-c": c[0]}, alpha=0.05).p_value == pytest.approx(p_f[0])
    assert np.mean(p_w <= 0.05) <= 0.1 and np.mean(p_f <= 0.05) <= 0.1
    # and they see a difference of 3 px per place
    assert np.mean(scipy.stats.wilcoxon(a - 3.0, b, axis=1).pvalue <= 0.05) >= 0.8


# --------------------------------------------------------------------------------------------------------------
# Bootstrap over places


def test_bootstrap_interval_of_known_answer_keeps_a_places_pairs_together():
    # 20 places, half with error 0 and half with error 1 on both their pairs. Resampling places, the mean is
    # Binomial(20, 1/2) / 20, whose 2.5 % and 97.5 % quantiles are 6/20 and 14/20 (scipy.stats.binom.ppf).
    place_values = np.repeat([0.0, 1.0], 10)
    values = np.repeat(place_values, 2)
    places = np.repeat(np.arange(20), 2)
    w = place_bootstrap_weights(20, n_resamples=20000, seed=0)
    iv = bootstrap_mean(values, places, w, level=0.95)
    lo, hi = scipy.stats.binom.ppf([0.025, 0.975], 20, 0.5) / 20
    assert (iv.estimate, iv.low, iv.high) == pytest.approx((0.5, lo, hi)) and (lo, hi) == (0.3, 0.7)
    # one pair per place gives the same interval: the duplicate pair adds nothing
    single = bootstrap_mean(place_values, np.arange(20), w, level=0.95)
    assert (single.low, single.high) == (iv.low, iv.high)
    # pairs taken as independent (40 units) would give the narrower Binomial(40, 1/2) / 40 interval
    pairs = bootstrap_mean(values, np.arange(40), place_bootstrap_weights(40, n_resamples=20000, seed=0), level=0.95)
    assert (pairs.low, pairs.high) == pytest.approx(tuple(scipy.stats.binom.ppf([0.025, 0.975], 40, 0.5) / 40))
    assert pairs.high - pairs.low < iv.high - iv.low
    # seeded: deterministic
    assert bootstrap_mean(values, places, place_bootstrap_weights(20, n_resamples=20000, seed=0), level=0.95) == iv


def test_bootstrap_cdf_band_and_coverage():
    errors = np.array([1.0, 2.0, 50.0, 80.0, 3.0, 100.0])
    places = np.array([0, 0, 1, 1, 2, 2])
    t = np.array([0.0, 2.0, 70.0, 200.0])
    f, lo, hi = bootstrap_cdf_band(errors, places, t, place_bootstrap_weights(3, n_resamples=2000, seed=1),
                                   level=0.9)
    np.testing.assert_allclose(f, [0.0, 2 / 6, 4 / 6, 1.0])
    assert (lo <= f + 1e-12).all() and (hi >= f - 1e-12).all() and lo[0] == hi[0] == 0 and lo[-1] == 1
    # coverage: place means with a place effect; the 95 % interval covers the true mean in about 95 % of data sets
    rng = np.random.default_rng(0)
    truth, hits = 10.0, 0
    w = place_bootstrap_weights(60, n_resamples=1000, seed=2)
    for _ in range(300):
        vals = np.repeat(rng.normal(truth, 4, 60), 3) + rng.normal(0, 4, 180)
        iv = bootstrap_mean(vals, np.repeat(np.arange(60), 3), w, level=0.95)
        hits += iv.low <= truth <= iv.high
    assert 0.9 <= hits / 300 <= 0.99
