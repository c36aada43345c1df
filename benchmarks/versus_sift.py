"""Every combination against the SIFT baseline, per pair condition: what the report shows for its representatives,
for any combination (extra aligners included).

    PYTHONPATH=src python benchmarks/versus_sift.py results/synthetic [--seed 0] [--combinations a-b c-d ...]

For each condition label of the pairs (``rectified/pairs.csv``: ``night-day``, ``summer-winter``, ...) and for all
pairs: each combination's mean / median error and failure rate (error over the run's threshold, ``scores.json``'s
``threshold_px``), its mean difference from SIFT on the same pairs with a 95 % bootstrap interval resampling places, and the
Wilcoxon signed-rank test on per-place mean errors (two-sided, Holm over the combinations shown), with the
report's own statistics (``landmarks.evaluate.inference``). Places: a pair's place is its map image's place.
Prints one markdown table per condition.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from landmarks.evaluate.inference import bootstrap_mean, place_bootstrap_weights, place_means, wilcoxon_tests

BASELINE = "none-sift"


def alignment_files(results: Path, seed: int) -> dict[str, Path]:
    """Combination name -> alignment CSV: the seed-free baseline's and every file of that seed."""
    files = sorted((results / "alignment").glob("*.csv")) + sorted((results / f"seeds/{seed}/alignment").glob("*.csv"))
    return {f.stem: f for f in files}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="a dataset's results folder, e.g. results/synthetic")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--combinations", nargs="*", help="default: every combination with an alignment file")
    args = parser.parse_args()
    pairs = pd.read_csv(args.results / "rectified/pairs.csv")
    records = pd.read_csv(args.results / "rectified/records.csv", dtype={"image_id": str})
    place_of = dict(zip(records.image_id, records.place))
    files = alignment_files(args.results, args.seed)
    names = [n for n in (args.combinations or files) if n != BASELINE]
    tables = {n: pd.read_csv(files[n], dtype={"map_image": str}).set_index("pair_id").sort_index()
              for n in [BASELINE, *names]}
    base = tables[BASELINE]
    conditions = pairs.set_index("pair_id").loc[base.index, "condition"].astype(str).to_numpy()
    threshold = float(pd.read_json(args.results / "scores.json").loc["threshold_px", BASELINE])  # at the run's width
    for cond in ["all", *sorted(set(conditions))]:
        keep = np.ones(len(base), bool) if cond == "all" else conditions == cond
        places = base.map_image.map(place_of).to_numpy()[keep]
        errors = {n: t.loc[base.index, "error_px"].to_numpy()[keep] for n, t in tables.items()}
        weights = place_bootstrap_weights(len(np.unique(places)), n_resamples=4000, seed=0)
        tests = wilcoxon_tests({n: place_means(e, places) for n, e in errors.items()}, BASELINE, alpha=0.05,
                               alternative="two-sided", include=names)
        b = errors[BASELINE]
        print(f"\n### {cond}: {keep.sum()} pairs, {len(np.unique(places))} places; {BASELINE} {b.mean():.2f} px mean, "
              f"{100 * np.mean(b > threshold):.1f} % failures\n")
        print("| combination | mean px | median px | failures % | x SIFT | minus SIFT [95 % CI] px | p (Holm) |")
        print("|---|---:|---:|---:|---:|---|---:|")
        for n in sorted(names, key=lambda n: errors[n].mean()):
            e, ci = errors[n], bootstrap_mean(errors[n] - b, places, weights, level=0.95)
            print(f"| {n} | {e.mean():.2f} | {np.median(e):.2f} | {100 * np.mean(e > threshold):.1f} | "
                  f"{e.mean() / b.mean():.2f} | {ci.estimate:+.2f} [{ci.low:+.2f}, {ci.high:+.2f}] | "
                  f"{tests[n].p_adjusted:.2g} |")


if __name__ == "__main__":
    main()
