"""Benchmark: calibration of the meaningfulness tests. Pass rates of the study's test and the calibrated one.

    python -m benchmarks.calibration [--draws 500] [--permutations 199] [--seed 0] [key=value ...]

The issue's simulation: 180 pairs from 60 places (3 queries each, one map image per place), ground truth
~ N(0, 23 px). Cases whose estimate is independent of the ground truth (the test's null hypothesis: a valid test
passes at most alpha of them): noise of 25, 40 and 100 px, a uniform guess in +-160 px, and a clustered case where
both the ground truth and an independent estimate share a component per place. One informative case: the ground
truth plus 10 px noise with 10 % uniform failures (a test should pass it). Each case is tested at the family level
0.05 and at the Šidák level of five representatives (0.0102), by

- the study's test (``landmarks.evaluate.stats.meaningfulness_test``: OLS of the estimate on the ground truth with
  the pairs beyond the failure threshold removed, score.failure_px, 70 px; two-sided F-test),
- the calibrated test (``landmarks.evaluate.inference.rank_meaningfulness_test``: one-sided Spearman on all pairs,
  place-block permutation null), and the same rank test with pairs taken as independent (plain permutations), to show
  what the place blocks are for.

Prints one markdown table. The tests' suite checks the calibrated test's rows (tests/test_evaluate_inference.py).
The threshold is the composed configuration's (``key=value`` overrides, as a stage takes them).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks import add_overrides, parse_args
from landmarks.evaluate.inference import rank_meaningfulness_pvalues
from landmarks.evaluate.stats import meaningfulness_test, sidak_level
from stages.cli import compose_config

N_PLACES, PER_PLACE, GT_SD = 60, 3, 23.0


def simulate(case: str, draws: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``(estimates, gt)``, shape (draws, 180)."""
    n = N_PLACES * PER_PLACE
    gt = rng.normal(0, GT_SD, (draws, n))
    if case == "uniform in +-160 px":
        return rng.uniform(-160, 160, (draws, n)), gt
    if case == "clustered by place":
        gt = np.repeat(rng.normal(0, 19, (draws, N_PLACES)), PER_PLACE, axis=1) + rng.normal(0, 13, (draws, n))
        est = np.repeat(rng.normal(0, 30, (draws, N_PLACES)), PER_PLACE, axis=1) + rng.normal(0, 10, (draws, n))
        return est, gt
    if case.startswith("informative"):
        est = gt + rng.normal(0, 10, (draws, n))
        failed = rng.random((draws, n)) < 0.10
        est[failed] = rng.uniform(-160, 160, int(failed.sum()))
        return est, gt
    return rng.normal(0, float(case.split()[1]), (draws, n)), gt


CASES = ["noise 25 px", "noise 40 px", "noise 100 px", "uniform in +-160 px", "clustered by place",
         "informative: gt + 10 px, 10 % failures"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=500)
    ap.add_argument("--permutations", type=int, default=199)
    ap.add_argument("--seed", type=int, default=0)
    add_overrides(ap)
    args = parse_args(ap)
    with compose_config(args.overrides) as cfg:
        # the study's failure threshold; the simulation's pixels are at the reference width, where it is stated
        failure_px = float(cfg.score.failure_px)
    family, sidak = 0.05, sidak_level(0.05, 5)
    places = np.repeat(np.arange(N_PLACES), PER_PLACE)
    rng = np.random.default_rng(args.seed)
    started = time.perf_counter()
    print(f"{args.draws} draws per case, {args.permutations} permutations, 180 pairs / 60 places, gt ~ N(0, 23 px); "
          f"pass rates at 0.05 and at the Šidák level {sidak:.4f} (null cases: a valid test stays at about alpha)\n")
    print("| case | null holds | study 0.05 | study Šidák | calibrated 0.05 | calibrated Šidák "
          "| rank, pairs independent 0.05 |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for case in CASES:
        est, gt = simulate(case, args.draws, rng)
        study = np.array([meaningfulness_test(a, g, threshold_px=failure_px).p_value for a, g in zip(est, gt)])
        study = np.where(np.isfinite(study), study, 1.0)
        _, cal = rank_meaningfulness_pvalues(est[:, None, :], gt, places=places, n_permutations=args.permutations,
                                             seed=args.seed + 1)
        _, naive = rank_meaningfulness_pvalues(est[:, None, :], gt, places=np.arange(gt.shape[1]),
                                               n_permutations=args.permutations, seed=args.seed + 2)
        null = "no" if case.startswith("informative") else "yes"
        rates = [np.mean(study <= family), np.mean(study <= sidak), np.mean(cal <= family), np.mean(cal <= sidak),
                 np.mean(naive <= family)]
        print(f"| {case} | {null} | " + " | ".join(f"{100 * r:.1f} %" for r in rates) + " |")
    print(f"\n({time.perf_counter() - started:.1f} s)")


if __name__ == "__main__":
    main()
