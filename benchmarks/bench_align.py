"""Benchmark: seconds per pair of every aligner (matching only; detections are given) on the synthetic world's pairs.

    python -m benchmarks.bench_align [--pairs 20] [--detections 8] [--aligners sift,sift_study,template,...]
                                     [key=value ...]

The pairs are the synthetic world's evaluation pairs as the pipeline has them (conf/dataset/synthetic.yaml composed
with the ``key=value`` overrides as a stage composes it; its loader, split and rectification:
``benchmarks.tune_sift.evaluation_set``), ``--pairs`` of them spread evenly, at the evaluation width (320 x 160 by
default). The detections are the world's own static instances (``landmarks.detect.world_labels.static_instances``
of each image's labels: buildings, lamp posts, sign poles, trees, the skyline; at least 0.1 % of the image and at
most infer.max_area_fraction, as the infer stage keeps), the ``--detections`` largest per image (0: all). Each
aligner is built from its composed conf/aligner/<name>.yaml, as the align stage builds it. Prints, per aligner, the
mean seconds per pair, the mean absolute error against the ground truth (a sanity check, not an evaluation: the
detections are the world's, not a detector's) and the undecided count. The world is rendered first (a few seconds
per ten images on 2 cores); only the timed aligner calls count.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks import add_overrides, parse_args
from benchmarks.tune_sift import evaluation_set
from landmarks.data.synthetic import is_static
from landmarks.detect.world_labels import static_instances
from landmarks.types.detections import Detections
from stages.cli import build_component, component, compose_config

# The aligners timed by default: the SIFT baseline (conf and the study's), the study's seven, and fused.
ALIGNERS = "sift,sift_study,template,conv,conv_colour,sift_masked,position,mean_colour,colour_hist,fused"


def world_detections(labels: np.ndarray, shape: tuple[int, int], most: int, max_area: float) -> Detections:
    """The static instances of ``labels`` at ``shape`` = (h, w) as detections (score 1), the ``most`` largest
    (0: all)."""
    masks = static_instances(labels, is_static, shape, max_area_fraction=max_area)
    if most and len(masks) > most:
        area = masks.reshape(len(masks), -1).sum(axis=1)
        masks = masks[np.sort(np.argsort(-area, kind="stable")[:most])]
    return Detections.from_masks(masks)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=20)
    parser.add_argument("--detections", type=int, default=8, help="at most this many per image, the largest (0: all)")
    parser.add_argument("--aligners", default=ALIGNERS, help="comma-separated conf/aligner/ names")
    add_overrides(parser)
    args = parse_args(parser)

    with compose_config(["dataset=synthetic", *args.overrides]) as cfg:
        aligners = {name: build_component(component(cfg, "aligner", name).impl) for name in args.aligners.split(",")}
        labels = {name: component(cfg, "aligner", name).get("label", name) for name in aligners}
        evalset = evaluation_set(cfg, args.pairs, spread=True)
        max_area = float(cfg.infer.max_area_fraction)
    shape = next(iter(evalset.images.values())).shape[:2]
    detections = {i: world_detections(evalset.labels[i], shape, args.detections, max_area) for i in evalset.images}
    per_image = np.mean([len(d) for d in detections.values()])
    print(f"{len(evalset.pairs)} synthetic pairs at {shape[1]}x{shape[0]}, {per_image:.1f} detections per image "
          f"(the world's static instances, at most {args.detections or 'all'}), shifts in "
          f"[{min(g for _, _, g in evalset.pairs):.1f}, {max(g for _, _, g in evalset.pairs):.1f}] px")
    print(f"{'aligner':24s} {'s/pair':>9s} {'mean err px':>12s} {'undecided':>10s}")
    for name, aligner in aligners.items():
        errors, undecided, seconds = [], 0, 0.0
        for map_id, query_id, gt in evalset.pairs:
            map_det, query_det = (detections[map_id], detections[query_id]) if aligner.uses_detections else (None, None)
            t0 = time.perf_counter()
            result = aligner(evalset.images[map_id], evalset.images[query_id], map_det, query_det)
            seconds += time.perf_counter() - t0
            errors.append(abs(result.shift_px - gt))
            undecided += not result.ok
        label = f"{name} ({labels[name]})"
        print(f"{label:24s} {seconds / len(evalset.pairs):9.4f} {np.mean(errors):12.2f} {undecided:10d}", flush=True)


if __name__ == "__main__":
    main()
