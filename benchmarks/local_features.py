"""Local-feature baselines side by side (issue 31): SIFT and the learned backends, each as conf/aligner/ builds it.

    python -m benchmarks.local_features [--aligners sift,xfeat] [--data ../shared/data] \
        [--synthetic results/synthetic/rectified] [--threads 2] [key=value ...]

The pairs and groups of ``benchmarks/sift_speed.py``: planetarium places 1-3 and stromovka places 0-50 (``tune``:
where SIFT's default was tuned) against planetarium places 4-5 and stromovka 51-100 (``held``); the synthetic
world's daylight and night queries against its 04:00 night map (never tuned on). Per aligner and group: mean /
median absolute error (px at 320 wide) and failure rate (error > score.failure_px, 70 px at 320 wide); ``teach`` ms: a repeat loop with the map
features computed once at teach time (query extraction, matching, voting), ``call`` ms: whole calls (both
extractions); each the smallest mean of ``--runs`` runs over the first ``--timed-pairs`` pairs of each real set.
Nothing is tuned here: the aligners run with conf's settings (weights: ``python -m stages.fetch_weights``), composed
with the ``key=value`` overrides as a stage composes them (``stages.cli.compose_config``).
``xfeat_star`` (not a conf aligner: a candidate) is kornia's semi-dense XFeat* (``match_xfeat_star``: coarse
matches refined to sub-cell positions) with ``xfeat``'s vertical limit and vote; it has no teach-time half, so its
``teach`` column is a whole call too.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np
import torch

from benchmarks import add_overrides, parse_args
from benchmarks.sift_speed import real_groups, synthetic_group
from stages.cli import build_component, compose_config, layout_of


class XFeatStar:
    """XFeat*'s refined matches of a pair, then ``fine``'s vertical limit and histogram vote (``fine``: the xfeat
    aligner, whose backend holds the network)."""

    uses_detections = False

    def __init__(self, fine):
        self.fine = fine

    def teach(self, map_img):
        return map_img

    def repeat(self, map_img, query_img):
        return self(map_img, query_img)

    def __call__(self, map_img, query_img, map_det=None, query_det=None):
        def tensor(img):
            return torch.from_numpy(np.ascontiguousarray(img, np.float32) / 255.0).permute(2, 0, 1)[None]

        net = self.fine.backend.model()
        with torch.inference_mode():
            m, q = net.match_xfeat_star(tensor(map_img), tensor(query_img))
        m, q = m.float().numpy(), q.float().numpy()
        width = query_img.shape[1]
        keep = np.abs(q[:, 1] - m[:, 1]) <= self.fine.max_dy_px * width / self.fine.reference_width
        return self.fine.vote((q[keep, 0] - m[keep, 0]).astype(np.float64), width)


def build(name: str, overrides: tuple[str, ...] = ()):
    """The aligner conf/aligner/<name>.yaml builds (with Hydra ``overrides``), or the ``xfeat_star`` candidate."""
    conf_name = "xfeat" if name == "xfeat_star" else name
    with compose_config([f"+aligner={conf_name}", *overrides]) as cfg:
        aligner = build_component(cfg.aligner.impl)
    return XFeatStar(aligner) if name == "xfeat_star" else aligner


def loop_ms(step, items, runs: int) -> float:
    best = float("inf")
    for _ in range(runs):
        t0 = time.perf_counter()
        for item in items:
            step(*item)
        best = min(best, (time.perf_counter() - t0) / max(1, len(items)))
    return 1e3 * best


def run(aligner, group, timed: int, runs: int) -> dict:
    taught = {m: aligner.teach(group.images[m]) for m in {m for m, _, _ in group.pairs}}
    err = np.array([abs(aligner.repeat(taught[m], group.images[q]).shift_px - g) for m, q, g in group.pairs])
    frames = [(m, q) for m, q, _ in group.pairs[:timed]] if group.name != "synthetic" else []
    teach = loop_ms(lambda m, q: aligner.repeat(taught[m], group.images[q]), frames, runs) if frames else np.nan
    call = loop_ms(lambda m, q: aligner(group.images[m], group.images[q]), frames, runs) if frames else np.nan
    return {"err": err, "teach_ms": teach, "call_ms": call}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--aligners", default="sift,xfeat", help="conf aligners, or xfeat_star")
    parser.add_argument("--data", type=Path, default=None,
                        help="a folder holding planetarium/ and stromovka/ (default: each conf's dataset.loader.root)")
    parser.add_argument("--synthetic", type=Path, default=None,
                        help="a rectified synthetic artifact (default: the synthetic dataset's, in the results layout)")
    parser.add_argument("--threads", type=int, default=2, help="OpenCV, BLAS and torch threads")
    parser.add_argument("--timed-pairs", type=int, default=50)
    parser.add_argument("--runs", type=int, default=3)
    add_overrides(parser)
    args = parse_args(parser)
    cv2.setNumThreads(args.threads)
    torch.set_num_threads(args.threads)
    groups = real_groups(args.data, args.overrides)
    if groups is None:
        return
    with compose_config(["dataset=synthetic", *args.overrides]) as cfg:
        synthetic = synthetic_group(args.synthetic or layout_of(cfg).rectified, cfg)
    if synthetic is not None:
        groups.append(synthetic)
    names = args.aligners.split(",")
    print(f"OpenCV {cv2.__version__}, torch {torch.__version__}, {args.threads} threads; ms per pair over the first "
          f"{args.timed_pairs} pairs of each real set, the smallest of {args.runs} runs; errors in px at 320 wide, "
          f"failures: error > {groups[0].fail_px:g} px")
    print("| aligner | set | pairs | mean / median px, failures | teach ms | call ms |")
    print("|---|---|---|---|---|---|")
    for name in names:
        aligner = build(name, args.overrides)
        for group in groups:
            result = run(aligner, group, args.timed_pairs, args.runs)
            for subset, keep in group.subsets.items():
                e = result["err"][keep]
                print(f"| {name} | {group.name} {subset} | {keep.sum()} | {e.mean():.2f} / {np.median(e):.2f}, "
                      f"{100 * np.mean(e > group.fail_px):.1f} % | {result['teach_ms']:.1f} | {result['call_ms']:.1f} |")


if __name__ == "__main__":
    main()
