"""Tune a learned local-feature baseline on the tune places only (issue 31): a grid of conf overrides, each scored
on planetarium places 1-3 and stromovka places 0-50, the places SIFT's default was tuned on (``sift_speed``'s
``tune`` subsets); the held-out places and the synthetic world are never read here.

    python -m benchmarks.tune_learned --aligner aliked_lightglue \
        --grid 'backend.detection_threshold=0.2,0.05' --grid 'glue.filter_threshold=0.1,0.3' [--data ../shared/data] \
        [key=value ...]

Each ``--grid`` is ``<key under aligner.impl>=<v1>,<v2>,...`` (or a whole key from ``aligner.``, for a value
that the aligner's conf interpolates from a part it composes); every combination of the grids runs (the first value
of each is conf's, so the first row is the aligner as conf has it). Prints per variant: mean / median absolute error
(px at 320 wide) and failures (error > score.failure_px, 70 px at 320 wide) on each set's tune pairs and on both
pooled (the objective: the lowest pooled mean wins), and the mean ms of a repeat with the map side at teach time.
The ``key=value`` overrides (Hydra's, as the stages take them) apply to every variant and to the data sets.
"""

from __future__ import annotations

import argparse
import itertools
import time
from pathlib import Path

import cv2
import numpy as np
import torch

from benchmarks import add_overrides, parse_args
from benchmarks.local_features import build
from benchmarks.sift_speed import real_groups


def tune_errors(aligner, group) -> tuple[np.ndarray, float]:
    """Absolute errors on the group's tune pairs, and the mean seconds of a repeat (map features taught once)."""
    keep = group.subsets["tune"]
    pairs = [p for p, k in zip(group.pairs, keep) if k]
    taught = {m: aligner.teach(group.images[m]) for m in {m for m, _, _ in pairs}}
    t0 = time.perf_counter()
    err = np.array([abs(aligner.repeat(taught[m], group.images[q]).shift_px - g) for m, q, g in pairs])
    return err, (time.perf_counter() - t0) / max(1, len(pairs))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--aligner", required=True)
    parser.add_argument("--grid", action="append", default=[], help="key=v1,v2 under aligner.impl (repeatable)")
    parser.add_argument("--data", type=Path, default=None,
                        help="a folder holding planetarium/ and stromovka/ (default: each conf's dataset.loader.root)")
    parser.add_argument("--threads", type=int, default=2, help="OpenCV, BLAS and torch threads")
    add_overrides(parser)
    args = parse_args(parser)
    cv2.setNumThreads(args.threads)
    torch.set_num_threads(args.threads)
    groups = real_groups(args.data, args.overrides)
    if groups is None:
        return
    fail_px = groups[0].fail_px
    keys = [g.split("=", 1)[0] for g in args.grid]
    values = [g.split("=", 1)[1].split(",") for g in args.grid]
    print(f"{args.aligner} on the tune places; errors in px at 320 wide, failures: error > {fail_px:g} px")
    print("| variant | " + " | ".join(f"{g.name} tune" for g in groups) + " | pooled | ms per repeat |")
    print("|---|" + "---|" * (len(groups) + 2))
    for combo in itertools.product(*values) if keys else [()]:
        overrides = [f"{k if k.startswith('aligner.') else 'aligner.impl.' + k}={v}" for k, v in zip(keys, combo)]
        aligner = build(args.aligner, [*args.overrides, *overrides])
        errs, secs = zip(*(tune_errors(aligner, g) for g in groups))
        cells = [f"{e.mean():.2f} / {np.median(e):.2f}, {100 * np.mean(e > fail_px):.1f} %" for e in errs]
        pooled = np.concatenate(errs)
        label = ", ".join(f"{k}={v}" for k, v in zip(keys, combo)) or "conf"
        print(f"| {label} | " + " | ".join(cells) + f" | {pooled.mean():.2f} / {np.median(pooled):.2f}, "
              f"{100 * np.mean(pooled > fail_px):.1f} % | {1e3 * np.mean(secs):.1f} |", flush=True)


if __name__ == "__main__":
    main()
