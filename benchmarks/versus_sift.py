"""Every combination against the SIFT baseline (or ``--baseline``, e.g. the strongest, none-aliked), per pair condition: what the report shows for its representatives,
for any combination (extra aligners included), over one seed or several.

    PYTHONPATH=src python benchmarks/versus_sift.py results/synthetic [--seeds 0 1 2] [--combinations a-b c-d ...] \
        [--figure cdf.png]

For each condition label of the pairs (``rectified/pairs.csv``: ``night-day``, ``summer-winter``, ...) and for all
pairs: each combination's mean / median error and failure rate (error over the run's threshold, ``scores.json``'s
``threshold_px``), its mean difference from SIFT on the same pairs with a 95 % bootstrap interval resampling places, and the
Wilcoxon signed-rank test on per-place mean errors (two-sided, Holm over the combinations shown), with the
report's own statistics (``landmarks.evaluate.inference``). Places: a pair's place is its map image's place.

With several seeds, a combination's errors are a (seeds x pairs) array (the baseline has no training seed: its one
run counts for every seed). Mean, median and failures pool the seeds; ``sd`` is the standard deviation over seeds
of the per-seed mean; the interval and the test treat a place's pairs of every seed as one unit (as the report
does); ``better in`` counts the seeds whose mean is below SIFT's. Prints one markdown table per condition;
``--figure`` also draws the error CDFs of the combinations shown, a panel per condition (all seeds pooled).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from landmarks.evaluate.figures import figure_png, plot_cdf
from landmarks.evaluate.inference import bootstrap_mean, place_bootstrap_weights, place_means, wilcoxon_tests

BASELINE = "none-sift"


def alignment_files(results: Path, seed: int) -> dict[str, Path]:
    """Combination name -> alignment CSV: the seed-free baseline's and every file of that seed."""
    files = sorted((results / "alignment").glob("*.csv")) + sorted((results / f"seeds/{seed}/alignment").glob("*.csv"))
    return {f.stem: f for f in files}


def seed_errors(results: Path, seeds: list[int], names: list[str] | None,
                baseline: str = BASELINE) -> tuple[pd.Index, dict[str, np.ndarray]]:
    """The baseline's pair ids and each combination's (seeds x pairs) errors in that order; a combination missing
    from any seed is left out (and named in a `#` line of the output)."""
    per_seed = [alignment_files(results, s) for s in seeds]
    wanted = names or sorted(set().union(*per_seed))
    base = pd.read_csv(per_seed[0][baseline]).set_index("pair_id").sort_index()
    errors = {}
    for n in dict.fromkeys([baseline, *wanted]):
        if not all(n in f for f in per_seed):
            print(f"# {n}: no alignment for every seed of {seeds}, left out", flush=True)
            continue
        errors[n] = np.stack([pd.read_csv(f[n]).set_index("pair_id").loc[base.index, "error_px"].to_numpy()
                              for f in per_seed])
    return base.index, errors


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="a dataset's results folder, e.g. results/synthetic")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--combinations", nargs="*", help="default: every combination with an alignment file")
    parser.add_argument("--baseline", default=BASELINE, help="the combination every other is compared with")
    parser.add_argument("--figure", type=Path, help="also write the error CDFs, a panel per condition, to this PNG")
    args = parser.parse_args()
    pairs = pd.read_csv(args.results / "rectified/pairs.csv").set_index("pair_id")
    records = pd.read_csv(args.results / "rectified/records.csv", dtype={"image_id": str})
    place_of = dict(zip(records.image_id, records.place))
    baseline = args.baseline
    index, errors = seed_errors(args.results, args.seeds, args.combinations, baseline)
    names = [n for n in errors if n != baseline]
    conditions = pairs.loc[index, "condition"].astype(str).to_numpy()
    all_places = pairs.loc[index, "map_id"].astype(str).map(place_of).to_numpy()
    threshold = float(pd.read_json(args.results / "scores.json").loc["threshold_px", baseline])  # at the run's width
    panels = ["all", *sorted(set(conditions))]
    fig = Figure(figsize=(5.0 * len(panels), 3.8), layout="constrained") if args.figure else None
    for k, cond in enumerate(panels):
        keep = np.ones(len(index), bool) if cond == "all" else conditions == cond
        places = all_places[keep]
        e = {n: v[:, keep] for n, v in errors.items()}
        weights = place_bootstrap_weights(len(np.unique(places)), n_resamples=4000, seed=0)
        tests = wilcoxon_tests({n: place_means(v, places) for n, v in e.items()}, baseline, alpha=0.05,
                               alternative="two-sided", include=names)
        b = e[baseline]
        print(f"\n### {cond}: {keep.sum()} pairs, {len(np.unique(places))} places, seeds {args.seeds}; {baseline} "
              f"{b.mean():.2f} px mean, {100 * np.mean(b > threshold):.1f} % failures\n")
        print(f"| combination | mean px | sd over seeds | median px | failures % | x {baseline} | minus {baseline} [95 % CI] px | "
              "p (Holm) | better in |")
        print("|---|---:|---:|---:|---:|---:|---|---:|---:|")
        for n in sorted(names, key=lambda n: e[n].mean()):
            v, ci = e[n], bootstrap_mean(e[n] - b, places, weights, level=0.95)
            seed_means = v.mean(axis=1)
            sd = f"{seed_means.std(ddof=1):.2f}" if len(seed_means) > 1 else "-"
            better = int(np.sum(seed_means < b.mean(axis=1)))
            print(f"| {n} | {v.mean():.2f} | {sd} | {np.median(v):.2f} | {100 * np.mean(v > threshold):.1f} | "
                  f"{v.mean() / b.mean():.2f} | {ci.estimate:+.2f} [{ci.low:+.2f}, {ci.high:+.2f}] | "
                  f"{tests[n].p_adjusted:.2g} | {better}/{len(seed_means)} |")
        if fig is not None:
            plot_cdf({n: e[n].ravel() for n in [baseline, *sorted(names, key=lambda n: e[n].mean())]},
                     ax=fig.add_subplot(1, len(panels), k + 1), threshold_px=threshold, max_t_px=threshold,
                     title=f"{cond}: {keep.sum()} pairs, seeds {args.seeds}")
    if fig is not None:
        args.figure.write_bytes(figure_png(fig))
        print(f"\nfigure -> {args.figure}")


if __name__ == "__main__":
    main()
