"""Real time on a CPU: a landmark aligner end to end (network on the query image + matching) against the
baselines (SIFT, the strongest of conf's ``pipeline.baseline``, and XFeat), in the same run, on a dataset's
evaluation pairs, with the map images' detections computed once at teach time (``landmarks.realtime.RouteMap``),
as a robot would.

    python -m benchmarks.bench_realtime [--method autodidact32] [--pairs 60] [--profiles 0,3] [key=value ...]
    (e.g. dataset=stromovka; the configuration is composed with these overrides as a stage composes it)

Needs the pipeline's rectified images and the method's trained detector (`dvc repro`, or the stages). For each
speed profile (the levers, cumulative from the pipeline's own settings) it prints and writes, per aligner: seconds
per frame (network, matching, total), pairs per second, the ratios to SIFT's and to the strongest baseline's
seconds per pair measured in the same run, and the alignment accuracy on the same pairs (mean absolute error,
failure rate), so that a lever is kept only where accuracy holds. Results go to ``results/benchmarks.json`` (key
``realtime``), written atomically. Then, with ``--in-flight`` (a PROFILES index, default ``IN_FLIGHT_PROFILE``),
the same frames with ``--workers`` frames in flight, each worker with its own single-threaded detector
(``landmarks.realtime.align_in_flight``), and the baselines the same way (``repeat_in_flight``, one thread per
frame): throughput (pairs per second) and each frame's latency. Run it on an otherwise idle machine: the figures
are wall-clock times.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np
import torch
from hydra.utils import instantiate

from benchmarks import add_overrides, parse_args
from landmarks.align.base import repeat
from landmarks.align.base import teach as teach_side
from landmarks.artifacts.atomic import write_json_atomic
from landmarks.artifacts.rectified import Rectified
from landmarks.detect.detector import DetectorSpec, load_detector
from landmarks.realtime import FastDetector, RouteMap, SpeedProfile, onnx_export
from landmarks.realtime.in_flight import align_in_flight, repeat_in_flight
from stages.cli import build_component, component, compose_config, layout_of, resolve_path

PROFILES = [  # the levers README's table reports; the first is the pipeline's own setting (precision: infer.precision)
    SpeedProfile("pipeline (eager, 2 threads)", threads=2, precision="auto"),
    SpeedProfile("float32 (eager, 2 threads)", threads=2),
    # ONNX Runtime (the optional extra [onnx]): float32 only; no faster than bfloat16 here
    SpeedProfile("ONNX Runtime (backbone, RPN, mask) + 100 proposals", rpn_post_nms_top_n=100,
                 onnx=("backbone", "rpn_head", "mask_head"), threads=2),
    # bfloat16 autocast: native on CPUs with AMX / AVX512-BF16 (landmarks.detect.precision)
    SpeedProfile("bfloat16 + channels-last", precision="bfloat16", channels_last=True, threads=2),
    SpeedProfile("bfloat16 + channels-last + 100 proposals", rpn_post_nms_top_n=100, precision="bfloat16",
                 channels_last=True, threads=2),
    SpeedProfile("bfloat16 + channels-last + 50 proposals", rpn_pre_nms_top_n=100, rpn_post_nms_top_n=50,
                 precision="bfloat16", channels_last=True, threads=2),
]
PROFILES = [p for p in PROFILES if not p.onnx or onnx_export.available()]  # without the extra [onnx]: no ONNX row

# For the frames-in-flight run: bfloat16 + channels-last + 100 proposals, 80 ms per frame on 2 threads against
# float32's 159, on all 180 synthetic evaluation pairs conv_colour 13.25 px / 5.0% failures against the pipeline's
# 12.56 px / 4.4% (one pair more), template 10.58 against 12.85; 50 proposals cost more (sift_masked 7.67 -> 8.82)
IN_FLIGHT_PROFILE = [p.name for p in PROFILES].index("bfloat16 + channels-last + 100 proposals")


def accuracy(estimates: list[float], gts: list[float], threshold: float) -> dict:
    errors = np.abs(np.asarray(estimates) - np.asarray(gts))
    return {"mean_error_px": float(errors.mean()), "median_error_px": float(np.median(errors)),
            "failure_rate": float((errors > threshold).mean())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", default="autodidact32")
    parser.add_argument("--pairs", type=int, default=60, help="evaluation pairs (spread over fold 0's pairs)")
    parser.add_argument("--profiles", default=None, help="comma-separated indices into PROFILES (default: all)")
    parser.add_argument("--out", default=None, help="default: <results>/benchmarks.json")
    parser.add_argument("--in-flight", type=int, default=IN_FLIGHT_PROFILE,
                        help="PROFILES index run with --workers frames in flight, 1 thread each (-1: skip)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--markdown", type=Path, default=None, help="also write the tables as a generated page")
    add_overrides(parser)
    args = parse_args(parser)

    with compose_config(args.overrides) as cfg:
        # the baselines compared: SIFT, the strongest (conf's, chosen on the tune places) and XFeat, the fastest
        strongest = str(cfg.pipeline.baseline.aligner)
        baselines = list(dict.fromkeys(["sift", strongest, "xfeat"]))
        aligner_cfgs = {name: component(cfg, "aligner", name)
                        for name in [*cfg.pipeline.aligners, *cfg.pipeline.extra_aligners, *baselines]}
    dataset = cfg.dataset.name
    layout = layout_of(cfg)
    rect = Rectified.open(layout.rectified)
    fold = rect.folds[0]
    by_id = {p.pair_id: p for p in rect.pairs}
    fold_pairs = [by_id[i] for i in fold.eval_pair_ids]
    pairs = [fold_pairs[i] for i in np.linspace(0, len(fold_pairs) - 1, min(args.pairs, len(fold_pairs))).astype(int)]
    images = {i: rect.eval_image(i) for p in pairs for i in (p.map_id, p.query_id)}
    maps = {p.map_id: images[p.map_id] for p in pairs}
    threshold = float(cfg.score.failure_px) * rect.meta["eval_width"] / float(cfg.score.reference_width)
    gts = [p.gt_px for p in pairs]
    aligners = {name: build_component(c.impl) for name, c in aligner_cfgs.items()}  # as the align stage builds them
    weights = cfg.model.get("weights")  # the detector built as the infer stage builds it
    spec = DetectorSpec(partial(instantiate, cfg.model.builder, _convert_="all"),
                        resolve_path(weights) if weights else None, int(cfg.seed))
    model = load_detector(spec, layout.model_of(args.method) / f"{layout.fold(fold.index)}.pt")
    print(f"{dataset}, {args.method} detector (fold {fold.index}), {len(pairs)} pairs, {len(maps)} map images, "
          f"evaluation size {images[pairs[0].map_id].shape[1]}x{images[pairs[0].map_id].shape[0]}, "
          f"torch {torch.__version__}, {os.cpu_count()} CPUs")

    # the baselines, same run: whole pairs (as the align stage) and with the map side from teach time (a robot's)
    torch.set_num_threads(2)
    baseline_aligners = {name: aligners.pop(name) for name in baselines}
    taught = {name: {k: teach_side(a, v, None) for k, v in maps.items()} for name, a in baseline_aligners.items()}
    report = {"dataset": dataset, "method": args.method, "pairs": len(pairs), "cpus": os.cpu_count(),
              "strongest_baseline": strongest, "profiles": [],
              "baselines": {name: baseline_speed(a, taught[name], pairs, images, gts, threshold)
                            for name, a in baseline_aligners.items()}}
    for name, b in report["baselines"].items():
        print(f"{name}: {b['s_per_pair'] * 1e3:.0f} ms/pair, {b['s_per_pair_map_precomputed'] * 1e3:.0f} ms with the "
              f"map side from teach time ({b['pairs_per_s_map_precomputed']:.1f} pairs/s); mean error "
              f"{b['mean_error_px']:.2f} px")
    sift_s = report["baselines"]["sift"]["s_per_pair_map_precomputed"]
    strongest_s = report["baselines"][strongest]["s_per_pair_map_precomputed"]

    infer = cfg.infer
    profiles = [dataclasses.replace(PROFILES[0], precision=str(infer.precision)), *PROFILES[1:]]
    chosen = profiles if args.profiles is None else [profiles[int(i)] for i in args.profiles.split(",")]
    for profile in chosen:
        detector = FastDetector(model, profile, min_score=infer.min_score, max_area_fraction=infer.max_area_fraction,
                                mask_threshold=infer.mask_threshold)
        teach_start = time.perf_counter()
        teach = RouteMap.record(maps, detector)
        teach_s = (time.perf_counter() - teach_start) / len(maps)
        for _ in range(3):  # warm-up: allocations, TorchScript's profiling runs
            detector([images[pairs[0].query_id]])
        detect_s, dets = [], {}
        for p in pairs:
            start = time.perf_counter()
            dets[p.pair_id] = detector([images[p.query_id]])[0]
            detect_s.append(time.perf_counter() - start)
        row = {"profile": profile.name, "settings": profile.__dict__, "teach_s_per_map_image": teach_s,
               "detect_s": statistics.mean(detect_s), "detections_per_image": float(np.mean([len(d) for d in dets.values()])),
               "aligners": {}}
        for name, aligner in aligners.items():
            match_s, est = [], []
            for p in pairs:
                result, timing = teach.align(p.map_id, images[p.query_id], None, aligner, query_det=dets[p.pair_id])
                match_s.append(timing.match_s)
                est.append(result.shift_px)
            total = row["detect_s"] + statistics.mean(match_s)
            row["aligners"][name] = {"match_s": statistics.mean(match_s), "total_s": total, "pairs_per_s": 1 / total,
                                     "ratio_to_sift": total / sift_s, "ratio_to_strongest": total / strongest_s,
                                     **accuracy(est, gts, threshold)}
        report["profiles"].append(row)
        print(f"\n{profile.name}: network {row['detect_s'] * 1e3:.0f} ms/frame "
              f"({row['detections_per_image']:.1f} detections), teach {teach_s * 1e3:.0f} ms/map image")
        print(f"  {'aligner':<12} {'match ms':>8} {'total ms':>8} {'pairs/s':>7} {'/SIFT':>6} {'/' + strongest:>8} "
              f"{'mean px':>8} {'fail':>6}")
        for name, a in row["aligners"].items():
            print(f"  {name:<12} {a['match_s'] * 1e3:8.1f} {a['total_s'] * 1e3:8.1f} {a['pairs_per_s']:7.1f} "
                  f"{a['ratio_to_sift']:6.2f} {a['ratio_to_strongest']:8.2f} {a['mean_error_px']:8.2f} "
                  f"{a['failure_rate']:6.3f}")

    if args.in_flight >= 0:
        report["in_flight"] = in_flight(args, profiles[args.in_flight], model, infer, baseline_aligners, taught,
                                        maps, pairs, images, aligners, gts, threshold, strongest)

    out = Path(args.out) if args.out else layout.root.parent / "benchmarks.json"
    existing = json.loads(out.read_text()) if out.is_file() else {}
    write_json_atomic(out, {**existing, "realtime": report})
    if args.markdown:
        command = " ".join(["python -m benchmarks.bench_realtime", *sys.argv[1:]])
        args.markdown.write_text(f"Generated by `{command}` (docs/benchmarks.md says how); do not edit.\n\n"
                                 + markdown(report) + "\n")
    print(f"\n-> {out}")


def markdown(report: dict) -> str:
    """The report's tables: the baselines, each profile's aligners, and the frames in flight."""
    strongest = report["strongest_baseline"]
    lines = [(f"{report['dataset']}, {report['pairs']} pairs, the {report['method']} detector, {report['cpus']} CPUs; "
              f"the strongest baseline: {strongest}."), "",
             "| baseline | ms / pair | ms / pair, map side from teach time | pairs / s | mean px | failures |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {name} | {b['s_per_pair'] * 1e3:.1f} | {b['s_per_pair_map_precomputed'] * 1e3:.1f} | "
              f"{b['pairs_per_s_map_precomputed']:.1f} | {b['mean_error_px']:.2f} | {b['failure_rate']:.1%} |"
              for name, b in report["baselines"].items()]
    for row in report["profiles"]:
        lines += ["", (f"Profile: {row['profile']}; network {row['detect_s'] * 1e3:.0f} ms a frame "
                       f"({row['detections_per_image']:.1f} detections)."), "",
                  f"| aligner | match ms | total ms | pairs / s | / SIFT | / {strongest} | mean px | failures |",
                  "|---|---|---|---|---|---|---|---|"]
        lines += [f"| {name} | {a['match_s'] * 1e3:.1f} | {a['total_s'] * 1e3:.1f} | {a['pairs_per_s']:.1f} | "
                  f"{a['ratio_to_sift']:.2f} | {a['ratio_to_strongest']:.2f} | {a['mean_error_px']:.2f} | "
                  f"{a['failure_rate']:.1%} |" for name, a in row["aligners"].items()]
    if "in_flight" in report:
        row = report["in_flight"]
        lines += ["", f"{row['workers']} frames in flight ({row['profile']}); the baselines the same way: " + ", ".join(
            f"{name} {b['pairs_per_s']:.1f} pairs / s" for name, b in row["baselines"].items()) + ".", "",
                  (f"| aligner | pairs / s | SIFT's pairs / s over its | {strongest}'s over its | latency ms | mean px "
                   "| failures |"), "|---|---|---|---|---|---|---|"]
        lines += [f"| {name} | {a['pairs_per_s']:.1f} | {a['ratio_to_sift']:.2f} | {a['ratio_to_strongest']:.2f} | "
                  f"{a['latency_s'] * 1e3:.0f} | {a['mean_error_px']:.2f} | {a['failure_rate']:.1%} |"
                  for name, a in row["aligners"].items()]
    return "\n".join(lines)


def baseline_speed(aligner, taught: dict, pairs, images, gts, threshold) -> dict:
    """A baseline's seconds per pair, whole (both sides extracted) and with ``taught``, the map side from teach
    time; its accuracy on the pairs (the teach-time estimates: the same as the whole pair's)."""
    whole = []
    for p in pairs:
        start = time.perf_counter()
        aligner(images[p.map_id], images[p.query_id], None, None)
        whole.append(time.perf_counter() - start)
    frame_s, est = [], []
    for p in pairs:
        start = time.perf_counter()
        est.append(repeat(aligner, taught[p.map_id], images[p.query_id], None).shift_px)
        frame_s.append(time.perf_counter() - start)
    per_frame = statistics.mean(frame_s)
    return {"s_per_pair": statistics.mean(whole), "s_per_pair_map_precomputed": per_frame,
            "pairs_per_s_map_precomputed": 1 / per_frame, **accuracy(est, gts, threshold)}


def in_flight(args, profile, model, infer, baseline_aligners, taught, maps, pairs, images, aligners, gts,
              threshold, strongest: str) -> dict:
    """Throughput with ``args.workers`` frames in flight, each worker with its own single-threaded detector;
    the baselines measured the same way (map side from teach time, one thread per frame), for the ratios."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    single = dataclasses.replace(profile, name=f"{profile.name}, 1 thread", threads=1)
    detectors = [FastDetector(model, single, min_score=infer.min_score, max_area_fraction=infer.max_area_fraction,
                              mask_threshold=infer.mask_threshold) for _ in range(args.workers)]
    for detector in detectors:  # warm-up (and the ONNX export, at the first frame)
        detector([images[pairs[0].query_id]])
    teach = RouteMap.record(maps, detectors[0])
    frames = [(p.map_id, images[p.query_id]) for p in pairs]

    row = {"profile": single.name, "workers": args.workers, "baselines": {}, "aligners": {}}
    for name, aligner in baseline_aligners.items():
        run = repeat_in_flight(aligner, taught[name], frames, args.workers)
        row["baselines"][name] = {"pairs_per_s": run.frames_per_s, "latency_s": run.latency_s}
    sift_pps, strongest_pps = (row["baselines"][b]["pairs_per_s"] for b in ("sift", strongest))
    print(f"\n{args.workers} frames in flight ({single.name}); " + ", ".join(
        f"{name} {b['pairs_per_s']:.1f} pairs/s" for name, b in row["baselines"].items()) + " the same way")
    print(f"  {'aligner':<12} {'pairs/s':>7} {'/SIFT':>6} {'/' + strongest:>8} {'latency ms':>10} {'mean px':>8} "
          f"{'fail':>6}")
    for name, aligner in aligners.items():
        run = align_in_flight(teach, frames, detectors, aligner)
        row["aligners"][name] = {"pairs_per_s": run.frames_per_s, "ratio_to_sift": sift_pps / run.frames_per_s,
                                 "ratio_to_strongest": strongest_pps / run.frames_per_s, "latency_s": run.latency_s,
                                 **accuracy([r.shift_px for r, _ in run.results], gts, threshold)}
        a = row["aligners"][name]
        print(f"  {name:<12} {a['pairs_per_s']:7.1f} {a['ratio_to_sift']:6.2f} {a['ratio_to_strongest']:8.2f} "
              f"{a['latency_s'] * 1e3:10.0f} {a['mean_error_px']:8.2f} {a['failure_rate']:6.3f}")
    torch.set_num_threads(threads)
    return row


if __name__ == "__main__":
    main()
